#!/usr/bin/env bash
# Runs `magnav demo` on every course here with two nav configs and prints the Table 2 lines of
# each, side by side per course: how a change of the navigation options does on courses it was
# not tuned on. Usage: compare_configs.sh MAGNAV CONFIG_A CONFIG_B [SEEDS]   (default 30 seeds)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../../.." && pwd)
magnav=$1 a=$2 b=$3 seeds=${4:-30}
for course in park corridors square winding sloppy; do
  for config in "$a" "$b"; do
    echo "== $course, $config"
    "$magnav" demo --scenario "$here/$course.json" --seeds "$seeds" --threads 0 --quiet \
      --config "$config" --demo-config "$root/config/demo/demo.json" |
      sed -n '/^method/,/^extension/p' | grep -v '^extension'
  done
done
