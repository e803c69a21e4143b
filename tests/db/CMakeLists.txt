# Storage tests. Out of the sanitizer pass: the crash test (it forks and kills children 100
# times: it exercises SQLite's recovery, not our memory use) and the 10^6-node limits test
# (~130 MB of text; a minute under Debug+ASan).
magnav_gtest(magnav_db_test
  SOURCES schema_test.cc route_repository_test.cc route_file_test.cc run_writer_test.cc
          run_sink_test.cc provenance_test.cc
  LIBS magnav_db nlohmann_json::nlohmann_json
  LABELS sanitize)  # one label: magnav_gtest passes a list to gtest_discover_tests unescaped
magnav_gtest(magnav_db_limits_test
  SOURCES limits_test.cc
  LIBS magnav_db
  LABELS db)
magnav_gtest(magnav_db_crash_test
  SOURCES crash_test.cc safety_latch_test.cc
  LIBS magnav_db
  LABELS db)
magnav_benchmark(magnav_db_bench
  SOURCES db_bench.cc
  LIBS magnav_db)
if(TARGET magnav_db_bench)
  target_compile_definitions(magnav_db_bench PRIVATE MAGNAV_BINARY_DIR="${PROJECT_BINARY_DIR}")
endif()
