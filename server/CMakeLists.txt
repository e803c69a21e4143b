# magnav_server: config, runtime, HTTP/WebSocket, CLI. May depend on everything below it.
add_library(magnav_server STATIC
  config/strict_json.cc
  config/config.cc
  config/nav_config.cc
  cli/serve.cc
  cli/demo.cc
  cli/tour.cc
  cli/replay.cc
)
target_include_directories(magnav_server PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(magnav_server
  PUBLIC magnav_nav magnav_sim magnav_db magnav_replay magnav_demo nlohmann_json::nlohmann_json Boost::headers Threads::Threads
  PRIVATE magnav_warnings)
target_compile_definitions(magnav_server PUBLIC BOOST_ASIO_NO_DEPRECATED)

add_executable(magnav cli/main.cc)
target_link_libraries(magnav PRIVATE magnav_server magnav_warnings)
set_target_properties(magnav PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
