#!/usr/bin/env bash
# Server benchmarks (scripts, not timed tests). Starts `magnav serve` on a free port with the
# default scenario at real time, then: wrk on GET /api/v1/state, WebSocket fan-out with 100
# clients at 20 Hz (publish-to-receive p50/p99, loop period p99), e-stop latency p99.
# usage: tests/server/bench/run_bench.sh [build-dir]   (default: build)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)
build=${1:-$root/build}
port=${MAGNAV_BENCH_PORT:-18080}
cd "$root"
"$build/magnav" serve --listen 127.0.0.1:$port --no-auto-teach --db "$(mktemp -u /tmp/magnav_bench_XXXXXX.db)" ${MAGNAV_BENCH_SERVE_ARGS:-} > /tmp/magnav_bench_serve.log 2>&1 &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
for _ in $(seq 1 100); do curl -fs "http://127.0.0.1:$port/healthz" > /dev/null && break; sleep 0.1; done
echo "== wrk GET /api/v1/state (2 threads, 64 connections, 10 s)"
wrk -t2 -c64 -d10s -s tests/server/bench/state.lua "http://127.0.0.1:$port"
echo "== WebSocket fan-out 100 clients at 20 Hz + e-stop latency (quiet, then with 2 import and 4 export loops)"
"$build/bench/magnav_ws_bench" --port $port --clients 100 --seconds 10 --estops 100
