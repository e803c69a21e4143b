# Device drivers: pure parser tests (vectors, generated streams, splits, corruption, clock wrap)
# and sessions against fake devices on pseudo-terminals and loopback TCP (a fake-device thread
# with a poll loop; no sleeps).
magnav_gtest(drivers_unit_tests
  SOURCES scip_parser_test.cc sensor_clock_test.cc hokuyo_session_test.cc
  LIBS magnav_hokuyo magnav_nav
  LABELS drivers sanitize)
target_include_directories(drivers_unit_tests PRIVATE ${PROJECT_SOURCE_DIR})

magnav_gtest(drivers_mip_tests
  SOURCES mip_test.cc
  LIBS magnav_microstrain magnav_nav
  LABELS drivers sanitize)
target_include_directories(drivers_mip_tests PRIVATE ${PROJECT_SOURCE_DIR})

magnav_gtest(drivers_base_tests
  SOURCES base_link_test.cc
  LIBS magnav_base magnav_base_reference
  LABELS drivers sanitize)
target_include_directories(drivers_base_tests PRIVATE ${PROJECT_SOURCE_DIR})

# `magnav probe` end to end against fake devices (runs the built executable).
magnav_gtest(drivers_probe_cli_tests
  SOURCES probe_cli_test.cc
  LIBS magnav_hokuyo magnav_microstrain magnav_base_reference nlohmann_json::nlohmann_json
  LABELS drivers cli)
target_include_directories(drivers_probe_cli_tests PRIVATE ${PROJECT_SOURCE_DIR})
add_dependencies(drivers_probe_cli_tests magnav)

magnav_benchmark(drivers_bench
  SOURCES drivers_bench.cc
  LIBS magnav_hokuyo magnav_microstrain magnav_robot magnav_base_reference)
if(TARGET drivers_bench)
  target_include_directories(drivers_bench PRIVATE ${PROJECT_SOURCE_DIR})
endif()

# Issue 22: the last byte of a scan in to the base command out, through the whole runtime.
magnav_benchmark(scan_to_command_bench
  SOURCES scan_to_command_bench.cc
  LIBS magnav_runtime magnav_storage magnav_robot magnav_base_reference)
if(TARGET scan_to_command_bench)
  target_include_directories(scan_to_command_bench PRIVATE ${PROJECT_SOURCE_DIR})
endif()

# RealRobot (server/drivers/robot) against scripted devices on socketpairs, injected time.
magnav_gtest(drivers_robot_tests
  SOURCES real_robot_test.cc
  LIBS magnav_robot magnav_base_reference
  LABELS drivers sanitize)
target_include_directories(drivers_robot_tests PRIVATE ${PROJECT_SOURCE_DIR})

# The end-to-end loop: the simulator's world as device bytes, the real drivers, the core, the
# commands back over the base link; compared with the direct path.
magnav_gtest(drivers_device_loop_tests
  SOURCES device_loop_test.cc
  LIBS magnav_server magnav_base_reference
  LABELS drivers)
target_include_directories(drivers_device_loop_tests PRIVATE ${PROJECT_SOURCE_DIR})
