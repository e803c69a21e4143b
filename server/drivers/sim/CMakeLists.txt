# magnav_sim: the simulated robot and world. Depends on magnav_nav types and Eigen only (it carries
# its own small JSON reader for scenario files, with line/column positions in errors).
add_library(magnav_sim STATIC
  geometry.cc
  json_reader.cc
  lidar_kernels.cc
  magnetic_field.cc
  ray_caster.cc
  scenario.cc
  scenario_world.cc
  simulator.cc
  simulator_drive.cc
  simulator_lidar.cc
  simulator_magnetometer.cc
  simulator_traffic.cc
  simulator_world.cc
  teach_driver.cc
  terrain.cc
)
target_include_directories(magnav_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_sim PUBLIC magnav_nav Eigen3::Eigen PRIVATE magnav_warnings)
