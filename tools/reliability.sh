#!/usr/bin/env bash
# The reliability and security suite against a real `magnav serve` (tools/reliability/suite.py):
# cross-site and rebinding cases, >= 100 SIGKILLs mid-run and mid-import with integrity, every
# acknowledged route version and the e-stop latch checked after each restart, and e-stop latency
# under 2 import + 4 export loops. Ends with `N passed, N failed`.
# Usage: tools/reliability.sh [BUILD_DIR] [suite options, e.g. --kills 200 --seed 7]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}; shift || true
cd "$root"
[ -x "$build/magnav" ] || tools/build.sh "$build"
exec python3 tools/reliability/suite.py --magnav "$build/magnav" --source "$root" --kills 100 --estops 100 "$@"
