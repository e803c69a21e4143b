# magnav_sim: the simulated robot and world. Depends on magnav_nav types and Eigen only.
add_library(magnav_sim STATIC
  sim_placeholder.cc
)
target_include_directories(magnav_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_sim PUBLIC magnav_nav Eigen3::Eigen PRIVATE magnav_warnings)
