# The server's layers: magnav_storage, magnav_runtime, magnav_api, magnav_http, and magnav_server
# (config, CLI) on top. Each may depend on the ones before it only.
# Beast is included by the network shell's translation units only (http/server.cc, listener.cc,
# http_session.cc, websocket_session.cc, foxglove_session.cc); the router, the REST handlers, the
# WebSocket and Foxglove protocols, handle_request and the static files are plain C++, tested
# without sockets. magnav_mcap (server/mcap/, std only) sits below all of them.

# The OpenAPI document in the tree is what the server serves: embedded at configure time.
set(MAGNAV_OPENAPI_SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/api/openapi.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${MAGNAV_OPENAPI_SOURCE})
file(READ ${MAGNAV_OPENAPI_SOURCE} MAGNAV_OPENAPI_JSON)
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/generated/server/api/openapi_embed.h
  CONTENT "#pragma once\n// Generated from server/api/openapi.json by server/CMakeLists.txt.\ninline constexpr const char* kOpenApiJson = R\"MAGNAV_OPENAPI(@MAGNAV_OPENAPI_JSON@)MAGNAV_OPENAPI\";\n"
  @ONLY)

# One library per layer (server/README.md "Layers"): each links only the layers below it, so a
# call against the direction fails to link; tests/foundation/check_layers.sh fails on an include
# against it.
add_library(magnav_storage STATIC
  storage/memory_store.cc
  storage/db_store.cc
)
target_include_directories(magnav_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_storage PUBLIC magnav_nav magnav_db nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE magnav_warnings)

# Config files read strictly (std, nav options, nlohmann): below the runtime, which reads the
# robot description with it.
add_library(magnav_config STATIC
  config/strict_json.cc
  config/config.cc
  config/nav_config.cc
)
target_include_directories(magnav_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_config PUBLIC magnav_nav nlohmann_json::nlohmann_json PRIVATE magnav_warnings)

add_library(magnav_runtime STATIC
  runtime/mission.cc
  runtime/runtime.cc
  runtime/runtime_loop.cc
  runtime/runtime_pacing.cc
  runtime/runtime_commands.cc
  runtime/runtime_teach.cc
  runtime/event_code.cc
  runtime/sim_backend.cc
  runtime/replay_backend.cc
  runtime/robot_backend.cc
)
target_link_libraries(magnav_runtime PUBLIC magnav_storage magnav_config magnav_sim magnav_replay magnav_robot
  Threads::Threads PRIVATE magnav_warnings)

add_library(magnav_api STATIC
  api/router.cc
  api/request_policy.cc
  api/state_json.cc
  api/command_args.cc
  api/ws_protocol.cc
  api/handlers.cc
  api/route_handlers.cc
  api/run_handlers.cc
  api/route_provenance.cc
  api/run_mcap.cc
  api/run_files.cc
  api/scan_recording.cc
  api/foxglove_protocol.cc
  api/foxglove_messages.cc
  api/foxglove_subscriptions.cc
  api/foxglove_client_publish.cc
  api/foxglove_services.cc
  api/openapi.cc
  api/metrics.cc
)
target_include_directories(magnav_api PUBLIC ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(magnav_api PUBLIC magnav_runtime magnav_mcap nlohmann_json::nlohmann_json PRIVATE magnav_warnings)

add_library(magnav_http STATIC
  http/server.cc
  http/listener.cc
  http/http_session.cc
  http/websocket_session.cc
  http/request_handler.cc
  http/static_files.cc
  http/foxglove_session.cc
)
target_link_libraries(magnav_http PUBLIC magnav_api Boost::headers Threads::Threads PRIVATE magnav_warnings)
target_compile_definitions(magnav_http PUBLIC BOOST_ASIO_NO_DEPRECATED)

# The CLI: everything above.
add_library(magnav_server STATIC
  cli/serve.cc
  cli/serve_args.cc
  cli/serve_backend.cc
  cli/serve_robot.cc
  cli/demo.cc
  cli/tour.cc
  cli/arguments.cc
  cli/replay.cc
  cli/probe.cc
  cli/export.cc
)
target_include_directories(magnav_server PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(magnav_server
  PUBLIC magnav_http magnav_api magnav_runtime magnav_storage magnav_config magnav_nav magnav_sim magnav_db magnav_replay magnav_demo magnav_hokuyo magnav_microstrain magnav_base magnav_robot magnav_mcap nlohmann_json::nlohmann_json Boost::headers Threads::Threads
  PRIVATE magnav_warnings)
# The MQTT link (server/fleet, beside api/) is started by `serve` and `fleet-sim`.
target_link_libraries(magnav_server PUBLIC magnav_fleet)
target_compile_definitions(magnav_server PUBLIC BOOST_ASIO_NO_DEPRECATED)

add_executable(magnav cli/main.cc)
target_link_libraries(magnav PRIVATE magnav_server magnav_warnings)
set_target_properties(magnav PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
