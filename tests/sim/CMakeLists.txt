magnav_gtest(sim_test
  SOURCES sensors_test.cc scenario_test.cc physics_test.cc
  LIBS magnav_sim
  LABELS sim sanitize)

# One repeat run per single-navigator method on campus (and dcs): where and why each meets trouble.
add_executable(sim_campus_trouble campus_trouble.cc)
target_link_libraries(sim_campus_trouble PRIVATE magnav_sim magnav_warnings)
target_compile_definitions(sim_campus_trouble PRIVATE MAGNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

magnav_benchmark(sim_benchmark
  SOURCES sim_benchmark.cc
  LIBS magnav_sim)
