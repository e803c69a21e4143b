# magnav_demo: headless experiments (teach, repeat with each method, tours) on the simulator.
add_library(magnav_demo STATIC
  demo_placeholder.cc
)
target_include_directories(magnav_demo PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_demo PUBLIC magnav_nav magnav_sim magnav_db PRIVATE magnav_warnings)
