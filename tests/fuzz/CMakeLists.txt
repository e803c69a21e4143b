# The libFuzzer targets (README.md here). Configured only with -DMAGNAV_FUZZ=ON, in a build tree
# of its own, with CXX=clang++. Each target gets the few sources it needs, compiled with
# -fsanitize=fuzzer-no-link,address,undefined; nothing here includes Beast.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MAGNAV_FUZZ needs clang++ (libFuzzer): configure with CXX=clang++")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)

set(fuzz_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
               -fno-omit-frame-pointer)
add_compile_options(${fuzz_flags})
set(src ${PROJECT_SOURCE_DIR})

# The code under test, as small static libraries (one per module, only the sources needed).
add_library(fuzzlib_nav STATIC
  ${src}/nav/arbiter.cc ${src}/nav/compass_check.cc ${src}/nav/lateral_windows.cc
  ${src}/nav/localizer.cc ${src}/nav/navigation_core.cc ${src}/nav/navigation_core_ingest.cc ${src}/nav/navigators.cc ${src}/nav/recovery.cc ${src}/nav/compass_bias.cc ${src}/nav/dynamic_returns.cc
  ${src}/nav/route_map.cc ${src}/nav/run_counts.cc ${src}/nav/teach_recorder.cc ${src}/nav/telemetry.cc)
target_include_directories(fuzzlib_nav PUBLIC ${src})
target_link_libraries(fuzzlib_nav PUBLIC Eigen3::Eigen PRIVATE magnav_warnings)

# Route files need only the checksum and the file code (no SQLite).
add_library(fuzzlib_route_file STATIC ${src}/db/route_file.cc ${src}/db/route_file_csv.cc
  ${src}/db/route_file_json.cc ${src}/db/route_file_meta.cc ${src}/db/checksum.cc)
target_link_libraries(fuzzlib_route_file PUBLIC fuzzlib_nav PRIVATE nlohmann_json::nlohmann_json magnav_warnings)

add_library(fuzzlib_replay STATIC
  ${src}/server/drivers/replay/text_fields.cc ${src}/server/drivers/replay/route_log.cc
  ${src}/server/drivers/replay/carmen_log.cc)
target_link_libraries(fuzzlib_replay PUBLIC fuzzlib_nav PRIVATE magnav_warnings)

add_library(fuzzlib_sim STATIC
  ${src}/server/drivers/sim/geometry.cc ${src}/server/drivers/sim/json_reader.cc
  ${src}/server/drivers/sim/lidar_kernels.cc
  ${src}/server/drivers/sim/magnetic_field.cc ${src}/server/drivers/sim/ray_caster.cc
  ${src}/server/drivers/sim/scenario.cc ${src}/server/drivers/sim/scenario_world.cc
  ${src}/server/drivers/sim/simulator.cc ${src}/server/drivers/sim/simulator_drive.cc
  ${src}/server/drivers/sim/simulator_lidar.cc ${src}/server/drivers/sim/simulator_magnetometer.cc
  ${src}/server/drivers/sim/simulator_traffic.cc ${src}/server/drivers/sim/simulator_world.cc
  ${src}/server/drivers/sim/teach_driver.cc)
target_link_libraries(fuzzlib_sim PUBLIC fuzzlib_nav PRIVATE magnav_warnings)

add_library(fuzzlib_config STATIC
  ${src}/server/config/strict_json.cc ${src}/server/config/config.cc
  ${src}/server/config/nav_config.cc)
target_link_libraries(fuzzlib_config PUBLIC fuzzlib_nav nlohmann_json::nlohmann_json PRIVATE magnav_warnings)

# The device parsers (pure parts only: no session, no device_io). nav_scan.h and nav_sample.h are
# header-only bridges to nav/types.h.
add_library(fuzzlib_devices STATIC
  ${src}/server/drivers/hokuyo/scip_parser.cc ${src}/server/drivers/hokuyo/scip_messages.cc
  ${src}/server/drivers/hokuyo/scip_encoder.cc ${src}/server/drivers/hokuyo/sensor_clock.cc
  ${src}/server/drivers/hokuyo/scan.cc
  ${src}/server/drivers/microstrain/mip_parser.cc ${src}/server/drivers/microstrain/mip_messages.cc
  ${src}/server/drivers/microstrain/mag_heading.cc ${src}/server/drivers/base/base_link.cc)
target_link_libraries(fuzzlib_devices PUBLIC fuzzlib_nav PRIVATE magnav_warnings)

# The REST side: router, handlers, the runtime and the in-memory store (the db library is
# whole: the runtime and the store use its repository helpers). The OpenAPI text is embedded as
# in server/CMakeLists.txt.
file(READ ${src}/server/api/openapi.json MAGNAV_OPENAPI_JSON)
file(CONFIGURE OUTPUT ${CMAKE_BINARY_DIR}/generated/server/api/openapi_embed.h
  CONTENT "#pragma once\n// Generated from server/api/openapi.json by tests/fuzz/CMakeLists.txt.\ninline constexpr const char* kOpenApiJson = R\"MAGNAV_OPENAPI(@MAGNAV_OPENAPI_JSON@)MAGNAV_OPENAPI\";\n"
  @ONLY)
add_library(fuzzlib_api STATIC
  ${src}/db/database.cc ${src}/db/route_repository.cc ${src}/db/run_repository.cc
  ${src}/db/run_types.cc ${src}/db/run_writer.cc ${src}/db/schema.cc ${src}/db/sqlite.cc
  ${src}/db/safety_latch.cc ${src}/db/session_marker.cc ${src}/db/sample_columns.cc
  ${src}/server/runtime/mission.cc ${src}/server/runtime/runtime.cc ${src}/server/runtime/event_code.cc
  ${src}/server/runtime/runtime_loop.cc ${src}/server/runtime/runtime_pacing.cc ${src}/server/runtime/runtime_commands.cc
  ${src}/server/runtime/runtime_teach.cc
  ${src}/server/storage/memory_store.cc ${src}/server/api/router.cc ${src}/server/api/request_policy.cc
  ${src}/server/api/state_json.cc
  ${src}/server/api/command_args.cc ${src}/server/api/ws_protocol.cc
  ${src}/server/api/handlers.cc ${src}/server/api/route_handlers.cc ${src}/server/api/run_handlers.cc
  ${src}/server/api/route_provenance.cc ${src}/server/api/openapi.cc ${src}/server/api/metrics.cc
  ${src}/server/api/run_mcap.cc ${src}/server/mcap/mcap_writer.cc ${src}/server/api/foxglove_protocol.cc
  ${src}/server/api/run_files.cc ${src}/server/api/scan_recording.cc
  ${src}/server/api/foxglove_messages.cc ${src}/server/api/foxglove_subscriptions.cc
  ${src}/server/api/foxglove_client_publish.cc ${src}/server/api/foxglove_services.cc)
# run_mcap.cc and foxglove_protocol.cc name the version (as the main tree does).
configure_file(${src}/cmake/version.h.in ${CMAKE_BINARY_DIR}/generated/magnav/version.h @ONLY)
target_include_directories(fuzzlib_api PUBLIC ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(fuzzlib_api
  PUBLIC fuzzlib_route_file fuzzlib_config nlohmann_json::nlohmann_json SQLite::SQLite3 Threads::Threads
  PRIVATE magnav_warnings)

# fuzz_target(NAME SOURCE LIBS...): bin/fuzz_NAME, corpus in corpus/NAME.
set(MAGNAV_FUZZ_TARGETS "")
function(fuzz_target name source)
  add_executable(fuzz_${name} ${source})
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN} magnav_warnings)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_compile_definitions(fuzz_${name} PRIVATE MAGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  set(MAGNAV_FUZZ_TARGETS ${MAGNAV_FUZZ_TARGETS} ${name} PARENT_SCOPE)
endfunction()

fuzz_target(route_json route_json.cc fuzzlib_route_file nlohmann_json::nlohmann_json)
fuzz_target(route_csv route_csv.cc fuzzlib_route_file nlohmann_json::nlohmann_json)
fuzz_target(route_geojson route_geojson.cc fuzzlib_route_file nlohmann_json::nlohmann_json)
fuzz_target(route_log route_log.cc fuzzlib_replay)
fuzz_target(carmen_log carmen_log.cc fuzzlib_replay)
fuzz_target(scenario scenario.cc fuzzlib_sim)
fuzz_target(config config.cc fuzzlib_config)
fuzz_target(http_target http_target.cc fuzzlib_api)
fuzz_target(rest_dispatch rest_dispatch.cc fuzzlib_api)
fuzz_target(ws_message ws_message.cc fuzzlib_api)
fuzz_target(foxglove_message foxglove_message.cc fuzzlib_api)
fuzz_target(scip_stream scip_stream.cc fuzzlib_devices)
fuzz_target(mip_stream mip_stream.cc fuzzlib_devices)
fuzz_target(base_line base_line.cc fuzzlib_devices)

# The list the scripts run (tools/test.sh, tools/fuzz.sh read it from the build tree).
string(REPLACE ";" "\n" targets_text "${MAGNAV_FUZZ_TARGETS}")
file(WRITE ${CMAKE_BINARY_DIR}/fuzz_targets.txt "${targets_text}\n")

# The route-file seeds are written by the exporter itself (make_route_seeds.cc; not run by the
# build: its output is committed under corpus/).
add_executable(make_route_seeds make_route_seeds.cc)
target_link_libraries(make_route_seeds PRIVATE fuzzlib_route_file magnav_warnings)
target_link_options(make_route_seeds PRIVATE -fsanitize=address,undefined)
set_target_properties(make_route_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
