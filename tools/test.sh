#!/usr/bin/env bash
# The README's test command: installs what is missing, builds with warnings as errors, runs every
# test (CTest: unit, integration, real-data, browser), then the sanitizer build of the tests.
# MAGNAV_SKIP_SANITIZE=1 skips the ASan+UBSan pass; MAGNAV_SKIP_FUZZ=1 skips the fuzz stage (the
# clang libFuzzer tree, each target for MAGNAV_FUZZ_RUNS executions, default 20000: tools/fuzz.sh).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
start=$(date +%s)
tools/install-deps.sh
jobs=${MAGNAV_JOBS:-$(nproc)}

echo "== build (RelWithDebInfo, -Werror)"
t0=$(date +%s)
tools/build.sh "$root/build" -DMAGNAV_WERROR=ON
echo "build: $(( $(date +%s) - t0 )) s"

echo "== tests"
t0=$(date +%s)
ctest --test-dir "$root/build" --output-on-failure -j "$jobs" --timeout 900
echo "tests: $(( $(date +%s) - t0 )) s"

if [ "${MAGNAV_SKIP_SANITIZE:-0}" != 1 ]; then
  echo "== sanitizer build (ASan+UBSan), tests labelled 'sanitize'"
  t0=$(date +%s)
  MAGNAV_BUILD_TYPE=Debug tools/build.sh "$root/build-asan" -DMAGNAV_SANITIZE=ON -DMAGNAV_WERROR=ON \
    -DMAGNAV_BUILD_BENCHMARKS=OFF
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir "$root/build-asan" --output-on-failure -j "$jobs" -L 'foundation|sanitize' --timeout 900
  echo "sanitizer pass: $(( $(date +%s) - t0 )) s"
fi
if [ "${MAGNAV_SKIP_FUZZ:-0}" != 1 ]; then
  echo "== fuzz (libFuzzer, clang, ASan+UBSan): every target of tests/fuzz from its corpus"
  t0=$(date +%s)
  MAGNAV_FUZZ_FRESH=1 MAGNAV_FUZZ_RUNS=${MAGNAV_FUZZ_RUNS:-20000} tools/fuzz.sh
  echo "fuzz stage: $(( $(date +%s) - t0 )) s"
fi
echo "all tests: $(( $(date +%s) - start )) s"
