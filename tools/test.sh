#!/usr/bin/env bash
# The README's test command: installs what is missing, builds with warnings as errors, runs every
# test (CTest: unit, integration, real-data, browser), then the sanitizer build of the tests.
# MAGNAV_SKIP_SANITIZE=1 skips the ASan+UBSan pass.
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
echo "all tests: $(( $(date +%s) - start )) s"
