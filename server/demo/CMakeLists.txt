# magnav_demo: headless experiments (teach, repeat with each method, tours) on the simulator.
# Reading config/demo/demo.json lives in server/cli (it needs server/config's strict reader).
add_library(magnav_demo STATIC
  batch.cc
  experiment.cc
  parallel.cc
  progress.cc
  report.cc
  suite.cc
  run_store.cc
)
target_include_directories(magnav_demo PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_demo
  PUBLIC magnav_nav magnav_sim magnav_db nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE magnav_warnings)
