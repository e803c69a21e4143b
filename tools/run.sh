#!/usr/bin/env bash
# The README's run command: installs what is missing, builds, and starts the supervisor with the
# simulated robot on the default scenario. Extra arguments go to `magnav serve`.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
MAGNAV_SKIP_BROWSER=1 tools/install-deps.sh
tools/build.sh "$root/build" -DMAGNAV_BUILD_TESTS=OFF
exec "$root/build/magnav" serve "$@"
