# magnav_replay: recorded-log drivers and parsers (route logs v1, CARMEN). Depends on magnav_nav.
add_library(magnav_replay STATIC
  replay_placeholder.cc
)
target_include_directories(magnav_replay PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_replay PUBLIC magnav_nav PRIVATE magnav_warnings)
