# Replay: parsers on small inline strings (fast, sanitize), and the real recorded data in
# ../shared/data through the navigation core (skips with a message when the data is absent).
magnav_gtest(replay_parser_tests
  SOURCES route_log_test.cc carmen_log_test.cc carmen_revisits_test.cc error_stats_test.cc
    route_log_driver_test.cc
  LIBS magnav_replay
  LABELS replay sanitize)

magnav_gtest(replay_data_tests
  SOURCES replay_data_test.cc
  LIBS magnav_replay
  LABELS replay data)
