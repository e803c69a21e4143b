# magnav demo / tour: the experiment library and the CLI on a small scenario.
magnav_gtest(demo_tests
  SOURCES demo_config_test.cc report_test.cc
  LIBS magnav_server magnav_demo
  LABELS demo sanitize)
