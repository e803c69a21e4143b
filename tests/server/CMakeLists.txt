# Server tests. Unit tests (router, mission, handlers on a FakeClock) run without sockets; the
# integration test starts the server on an ephemeral loopback port with a real Beast client.
magnav_gtest(server_unit_tests
  SOURCES mission_test.cc router_test.cc api_test.cc replay_backend_test.cc event_code_test.cc
          run_sink_test.cc
  LIBS magnav_server
  LABELS server sanitize)

magnav_gtest(server_integration_tests
  SOURCES integration_test.cc
  LIBS magnav_server
  LABELS server integration)

add_subdirectory(bench)
