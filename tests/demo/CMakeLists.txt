# magnav demo / tour: the experiment library and the CLI on a small scenario.
# demo_tests links only what it needs (the server's config reader and the CLI files of demo and
# tour, not the HTTP server) so that it builds quickly.
add_library(magnav_demo_cli STATIC
  ${PROJECT_SOURCE_DIR}/server/cli/demo.cc
  ${PROJECT_SOURCE_DIR}/server/cli/tour.cc
  ${PROJECT_SOURCE_DIR}/server/config/strict_json.cc
  ${PROJECT_SOURCE_DIR}/server/config/config.cc
  ${PROJECT_SOURCE_DIR}/server/config/nav_config.cc
)
target_include_directories(magnav_demo_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_demo_cli PUBLIC magnav_demo nlohmann_json::nlohmann_json PRIVATE magnav_warnings)

add_executable(demo_runner demo_main.cc)
target_link_libraries(demo_runner PRIVATE magnav_demo_cli magnav_warnings)

magnav_gtest(demo_tests
  SOURCES demo_config_test.cc report_test.cc
  LIBS magnav_demo_cli
  LABELS demo sanitize)
