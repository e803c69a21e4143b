cmake_minimum_required(VERSION 3.25)
project(magnav VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(MAGNAV_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(MAGNAV_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MAGNAV_BUILD_TESTS "Build the tests" ON)
option(MAGNAV_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)

add_library(magnav_warnings INTERFACE)
target_compile_options(magnav_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(MAGNAV_WERROR)
  target_compile_options(magnav_warnings INTERFACE -Werror)
endif()
if(MAGNAV_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# The libFuzzer tree (tests/fuzz/README.md): its own build directory, CXX=clang++, only the
# parsers under test and their small dependencies; nothing below this block is configured.
option(MAGNAV_FUZZ "Build only the libFuzzer targets of tests/fuzz (needs clang++)" OFF)
if(MAGNAV_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()

# Boost.Beast: Debian's libboost1.81-dev, never the default 1.74.
find_package(Boost 1.81...<1.82 REQUIRED CONFIG)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)

configure_file(cmake/version.h.in ${CMAKE_BINARY_DIR}/generated/magnav/version.h @ONLY)

add_subdirectory(nav)
add_subdirectory(server/drivers/sim)
add_subdirectory(db)
add_subdirectory(server/drivers/replay)
add_subdirectory(server/demo)
add_subdirectory(server)

if(MAGNAV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  if(MAGNAV_BUILD_BENCHMARKS)
    find_package(benchmark REQUIRED)
  endif()
  add_subdirectory(tests)
endif()
