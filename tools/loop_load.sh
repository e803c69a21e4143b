#!/usr/bin/env bash
# Control-loop period while runs are created and stopped and routes imported (issue 20): starts
# `magnav serve` on a fresh database at real time, waits for the auto-taught route, then for
# ROUNDS rounds: POST /runs, POST /runs/{id}/stop, POST /routes/import (a copy of the route under
# a new name); prints the loop period p50/p99/max and overruns from /metrics before and after.
# A benchmark script: it prints figures, asserts nothing.
# usage: tools/loop_load.sh [magnav binary] [rounds]   (default: build/magnav 30)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bin=${1:-$root/build/magnav}
rounds=${2:-30}
port=${MAGNAV_LOAD_PORT:-18181}
tmp=$(mktemp -d)
base="http://127.0.0.1:$port"
"$bin" serve --config "$root/config/magnav.json" --listen 127.0.0.1:$port --db "$tmp/m.db" \
  --scenario "${MAGNAV_LOAD_SCENARIO:-small}" ${MAGNAV_LOAD_SERVE_ARGS:-} > "$tmp/serve.log" 2>&1 &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null || true; rm -rf "$tmp"' EXIT
for _ in $(seq 1 300); do curl -fs "$base/healthz" > /dev/null && break; sleep 0.1; done
route=""
for _ in $(seq 1 1200); do
  route=$(curl -fs "$base/api/v1/routes" | python3 -c 'import json,sys; r=json.load(sys.stdin); print(r[0]["id"] if r else "")')
  [ -n "$route" ] && break
  sleep 0.5
done
[ -n "$route" ] || { echo "no route was taught"; tail "$tmp/serve.log"; exit 1; }
curl -fs "$base/api/v1/routes/$route/versions/1/export?format=json" > "$tmp/route.json"
metrics() {
  curl -fs "$base/metrics" | grep -E '^magnav_loop_period_seconds|^magnav_loop_overruns_total|^magnav_samples_dropped' | tr '\n' ' '
  echo
}
# Let the loop settle, then one window of 4096 cycles (~100 s at 40 Hz) is the figure: the
# rounds are spread over it.
echo "idle:  $(metrics)"
for i in $(seq 1 "$rounds"); do
  run=$(curl -fs -X POST "$base/api/v1/runs" -H 'Content-Type: application/json' \
    -d "{\"route_id\": $route}" | python3 -c 'import json,sys; print(json.load(sys.stdin).get("id",""))' || true)
  python3 - "$tmp/route.json" "$i" > "$tmp/import.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); d["name"] = "load-%s" % sys.argv[2]; print(json.dumps(d))
PY
  curl -fs -o /dev/null -X POST "$base/api/v1/routes/import?format=json" -H 'Content-Type: application/json' \
    --data-binary @"$tmp/import.json" || echo "import $i failed"
  sleep 1
  # Every state change carries Content-Type: application/json (the cross-site rule, issue 21).
  [ -n "$run" ] && { curl -fs -o /dev/null -X POST "$base/api/v1/runs/$run/stop" \
    -H 'Content-Type: application/json' -d '{}' || echo "stop of run $run failed"; }
  sleep 0.5
done
echo "load:  $(metrics)"
