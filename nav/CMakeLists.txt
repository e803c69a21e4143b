# magnav_nav: the navigation core. Depends on the C++ standard library and Eigen only.
add_library(magnav_nav STATIC
  route_map.cc
  telemetry.cc
)
target_include_directories(magnav_nav PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_nav PUBLIC Eigen3::Eigen PRIVATE magnav_warnings)
