#!/usr/bin/env bash
# Builds the libFuzzer tree (build-fuzz/, CXX=clang++, -DMAGNAV_FUZZ=ON) and runs every target of
# tests/fuzz for a fixed number of executions from its committed corpus (tests/fuzz/README.md).
# Usage: tools/fuzz.sh [extra cmake args...]
#   MAGNAV_FUZZ_RUNS   executions per target (default 1000000; tools/test.sh uses 20000)
#   MAGNAV_FUZZ_TARGETS space-separated subset (default: every target)
#   MAGNAV_FUZZ_BUILD  build directory (default build-fuzz)
#   MAGNAV_FUZZ_SKIP_BUILD=1  run what is built (e.g. two shards of targets side by side)
#   MAGNAV_FUZZ_FRESH=1  start from the committed seeds only, with libFuzzer's seed 1 (what
#                        tools/test.sh does: the same mutations every time); otherwise each
#                        target resumes from what earlier runs found, with a random seed
# Prints per target the executions, the time, and ok / CRASH / LEAK / TIMEOUT / OOM; the inputs
# that failed are in $MAGNAV_FUZZ_BUILD/artifacts/<target>/. Exit status 1 when any failed.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${MAGNAV_FUZZ_BUILD:-$root/build-fuzz}
runs=${MAGNAV_FUZZ_RUNS:-1000000}
jobs=${MAGNAV_JOBS:-$(nproc)}

t0=$(date +%s)
if [ "${MAGNAV_FUZZ_SKIP_BUILD:-0}" != 1 ]; then
  CXX=${MAGNAV_FUZZ_CXX:-clang++} cmake -S "$root" -B "$build" -DMAGNAV_FUZZ=ON -DMAGNAV_WERROR=ON \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
  cmake --build "$build" -j "$jobs"
  echo "fuzz build: $(( $(date +%s) - t0 )) s"
fi

targets=${MAGNAV_FUZZ_TARGETS:-$(cat "$build/fuzz_targets.txt")}
passed=0
failed=0
printf '%-14s %12s %9s  %s\n' target executions seconds result
for t in $targets; do
  work="$build/corpus/$t"       # the seeds plus what this run finds; the repo's corpus stays as is
  art="$build/artifacts/$t"
  log="$build/logs/$t.log"
  seed=0
  if [ "${MAGNAV_FUZZ_FRESH:-0}" = 1 ]; then rm -rf "$work"; seed=1; fi
  mkdir -p "$work" "$art" "$(dirname "$log")"
  s=$(date +%s.%N)
  rc=0
  ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1 \
    "$build/bin/fuzz_$t" -runs="$runs" -timeout=30 -rss_limit_mb=2048 -print_final_stats=1 \
    -seed="$seed" -artifact_prefix="$art/" "$work" "$root/tests/fuzz/corpus/$t" >"$log" 2>&1 || rc=$?
  secs=$(awk -v a="$s" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  result=ok
  if [ "$rc" != 0 ]; then
    if grep -q 'ERROR: LeakSanitizer' "$log"; then result=LEAK
    elif grep -q 'ERROR: libFuzzer: timeout' "$log"; then result=TIMEOUT
    elif grep -q 'ERROR: libFuzzer: out-of-memory' "$log"; then result=OOM
    else result=CRASH; fi
    result="$result (exit $rc; $log; input in $art/)"
  elif [ "${execs:-0}" -lt "$runs" ]; then
    result="FAILED: only ${execs:-0} of $runs executions ($log)"
  fi
  printf '%-14s %12s %9s  %s\n' "$t" "${execs:-?}" "$secs" "$result"
  if [ "$result" = ok ]; then passed=$((passed + 1)); else failed=$((failed + 1)); fi
done
echo "fuzz: $(( $(date +%s) - t0 )) s, $runs executions per target"
echo "$passed passed, $failed failed"
[ "$failed" = 0 ]
