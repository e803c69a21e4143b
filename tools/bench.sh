#!/usr/bin/env bash
# Every benchmark, printed (never asserted: these machines are shared and noisy).
#   nav_bench            one NavigationCore::step, 1081-beam scan, 10 km map (median, p99)
#   nav_localizer_bench  localizer predict/update
#   sim_benchmark        simulator + core real-time factor on `tour`, ray-cast cost per scan
#   magnav_db_bench      route save/load (10,000 nodes), sample rows through the writer
#   drivers_bench        SCIP (1081-beam MD scan) and MIP (0x80 packet) parse throughput
#   tests/server/bench   wrk on GET /api/v1/state, WebSocket fan-out, e-stop latency
# Usage: tools/bench.sh [BUILD_DIR]   (builds it first; MAGNAV_BENCH_SKIP_SERVER=1 skips wrk/WS)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}
cd "$root"
MAGNAV_SKIP_BROWSER=1 MAGNAV_WITH_TOOLS=1 tools/install-deps.sh
MAGNAV_BUILD_TYPE=Release tools/build.sh "$build"
for b in nav_bench nav_localizer_bench sim_benchmark magnav_db_bench drivers_bench; do
  echo "== $b"
  taskset -c 0 "$build/bench/$b" --benchmark_counters_tabular=true || echo "$b failed"
done
if [ "${MAGNAV_BENCH_SKIP_SERVER:-0}" != 1 ]; then
  tests/server/bench/run_bench.sh "$build"
fi
