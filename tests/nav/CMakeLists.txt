# Navigation core tests. The localizer's tests live in localizer/ (see the note in nav/localizer.h).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/localizer/CMakeLists.txt)
  add_subdirectory(localizer)
endif()

# Fast, pure unit tests of nav/: also run under ASan+UBSan (label sanitize).
magnav_gtest(nav_tests
  SOURCES
    lateral_windows_test.cc
    teach_recorder_test.cc
    navigation_core_test.cc
    navigators_test.cc
    arbiter_table_test.cc
    closed_loop_test.cc
    compass_check_test.cc
    recovery_test.cc
    compass_bias_test.cc
    dynamic_returns_test.cc
    run_counts_test.cc
  LIBS magnav_nav
  LABELS nav sanitize)

# Replaces the global operator new to count allocations: its own binary, not under sanitizers.
magnav_gtest(nav_allocation_tests
  SOURCES allocation_test.cc
  LIBS magnav_nav
  LABELS nav)

# One step with a 1081-beam scan on a 10 km map: median and p99 per step (tools/bench.sh).
magnav_benchmark(nav_bench
  SOURCES nav_bench.cc
  LIBS magnav_nav)

# The shipped config's "nav" section equals the NavOptions defaults; the loader is strict.
if(TARGET magnav_server)
  magnav_gtest(nav_config_tests
    SOURCES nav_config_test.cc
    LIBS magnav_server
    LABELS nav)
endif()
