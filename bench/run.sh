#!/usr/bin/env bash
# Every benchmark of bench/, one after the other (the README's Performance table):
#   bash bench/run.sh [--json] [--min-time S]   throughput (workloads 1-4), then bench/bake.sh (4-5),
#                                               then startup (the main job end to end, bench/startup.cpp)
# With --json, one JSON object {"throughput": {...}, "bake": {...}, "startup": {...}} on stdout.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${BUILD_DIR:-build}
json=0
for a in "$@"; do [ "$a" = --json ] && json=1; done
bash scripts/setup.sh >/dev/null
bash scripts/build.sh "$dir" >/dev/null
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/chainshift-xdg}
mkdir -p "$XDG_RUNTIME_DIR"
if [ $json -eq 1 ]; then
  throughput=$("$dir/throughput" tests/data "$@")
  bake=$(BUILD_DIR="$dir" bash bench/bake.sh --json cpu gpu)
  startup=$("$dir/startup" tests/data --json)
  echo "{\"throughput\": $throughput, \"bake\": $bake, \"startup\": $startup}"
else
  "$dir/throughput" tests/data "$@"
  echo
  BUILD_DIR="$dir" bash bench/bake.sh cpu gpu
  echo
  "$dir/startup" tests/data
fi
