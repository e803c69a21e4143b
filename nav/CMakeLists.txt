# magnav_nav: the navigation core. Depends on the C++ standard library and Eigen only.
add_library(magnav_nav STATIC
  arbiter.cc
  compass_check.cc
  lateral_windows.cc
  localizer.cc
  navigation_core.cc
  navigation_core_ingest.cc
  navigators.cc
  recovery.cc
  compass_bias.cc
  dynamic_returns.cc
  route_map.cc
  run_counts.cc
  teach_recorder.cc
  telemetry.cc
)
target_include_directories(magnav_nav PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_nav PUBLIC Eigen3::Eigen PRIVATE magnav_warnings)
