# Server tests. Unit tests (router, mission, handlers on a FakeClock) run without sockets; the
# integration test starts the server on an ephemeral loopback port with a real Beast client.
magnav_gtest(server_unit_tests
  SOURCES mission_test.cc router_test.cc api_test.cc api_runs_test.cc api_runtime_test.cc replay_backend_test.cc event_code_test.cc
          run_sink_test.cc ws_protocol_test.cc request_handler_test.cc run_mcap_test.cc
          foxglove_protocol_test.cc robot_backend_test.cc scan_recording_test.cc estop_latch_test.cc
          provenance_api_test.cc run_files_test.cc
  LIBS magnav_server magnav_base_reference
  LABELS server sanitize)

magnav_gtest(server_integration_tests
  SOURCES integration_test.cc
  LIBS magnav_server
  LABELS server integration)

add_subdirectory(bench)

# A slice of the reliability suite (tools/reliability/suite.py): the cross-site and rebinding
# cases, 5 SIGKILLs of a real `magnav serve` and the stale-sensor fault; the full run (100 kills,
# e-stop under load) is tools/reliability.sh.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME reliability_slice
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/reliability/suite.py --magnav $<TARGET_FILE:magnav>
            --source ${PROJECT_SOURCE_DIR} --only cross_site,kill_loop,stale_sensor --kills 5 --seed 3)
  set_tests_properties(reliability_slice PROPERTIES LABELS integration TIMEOUT 600)
endif()

# The MCAP writer (server/mcap) against an independent reader of the same specification.
magnav_gtest(mcap_tests
  SOURCES mcap_writer_test.cc
  LIBS magnav_mcap
  LABELS server sanitize)
