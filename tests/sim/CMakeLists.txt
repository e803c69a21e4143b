magnav_gtest(sim_test
  SOURCES sensors_test.cc scenario_test.cc physics_test.cc realism_test.cc terrain_test.cc
    lidar_kernels_test.cc
  LIBS magnav_sim
  LABELS sim sanitize)

# The ray casters (the LIDAR's fan sweep and the grid traversal) against brute force: the full
# set (~1 M rays), and a twentieth of it for the sanitizer pass.
magnav_gtest(sim_ray_caster_test
  SOURCES ray_caster_test.cc
  LIBS magnav_sim
  LABELS sim)
magnav_gtest(sim_ray_caster_quick_test
  SOURCES ray_caster_test.cc
  LIBS magnav_sim
  LABELS sim sanitize)
target_compile_definitions(sim_ray_caster_quick_test PRIVATE MAGNAV_RAY_TEST_SCALE=0.05)

# Whole shipped scenarios, teach runs, determinism over thousands of scans: not in the ASan pass.
magnav_gtest(sim_slow_test
  SOURCES slow_test.cc
  LIBS magnav_sim
  LABELS sim)

# One repeat run per method on a scenario (default campus): where and why each meets trouble.
add_executable(sim_campus_trouble campus_trouble.cc)
target_link_libraries(sim_campus_trouble PRIVATE magnav_sim magnav_warnings)
target_compile_definitions(sim_campus_trouble PRIVATE MAGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

magnav_benchmark(sim_benchmark
  SOURCES sim_benchmark.cc
  LIBS magnav_sim)
