#!/usr/bin/env bash
# Configures and builds one build tree. Usage: tools/build.sh [BUILD_DIR] [extra cmake args...]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$root/build}; shift || true
jobs=${MAGNAV_JOBS:-$(nproc)}
# ccache when the machine has it (optional: not installed by install-deps.sh). Paths under the
# checkout are hashed relative to it, so another clone of the project on this machine hits too.
launcher=()
if command -v ccache >/dev/null 2>&1 && [ "${MAGNAV_NO_CCACHE:-0}" != 1 ]; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$root}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=${MAGNAV_BUILD_TYPE:-RelWithDebInfo} "${launcher[@]}" "$@" >/dev/null
cmake --build "$build" -j "$jobs"
