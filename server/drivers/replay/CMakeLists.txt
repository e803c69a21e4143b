# magnav_replay: recorded-log drivers and parsers (route logs v1, CARMEN). Depends on magnav_nav.
add_library(magnav_replay STATIC
  text_fields.cc
  error_stats.cc
  route_log.cc
  carmen_log.cc
  carmen_revisits.cc
  route_replay.cc
  route_log_driver.cc
)
target_include_directories(magnav_replay PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_replay PUBLIC magnav_nav PRIVATE magnav_warnings)
