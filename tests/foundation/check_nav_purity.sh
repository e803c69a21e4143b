#!/usr/bin/env bash
# Fails (exit 1) when a source file under DIR includes Boost, SQLite or nlohmann headers, starts a
# thread, or reads a clock. Prints each offending line.
set -u
dir=${1:?usage: check_nav_purity.sh DIR}
pattern='#[[:space:]]*include[[:space:]]*[<"](boost/|sqlite3|nlohmann/|thread>|future>|chrono>|ctime>|time\.h>|sys/time\.h>)|std::(thread|jthread|async)\b|pthread_create|_clock::now|\btime\(|gettimeofday|clock_gettime|std::rand\(|random_device'
hits=$(grep -rnE --include='*.h' --include='*.hpp' --include='*.cc' --include='*.cpp' "$pattern" "$dir")
if [ -n "$hits" ]; then
  echo "nav/ must stay pure; offending lines:"
  echo "$hits"
  exit 1
fi
echo "nav purity: ok ($(find "$dir" -name '*.h' -o -name '*.cc' | wc -l) files checked)"
