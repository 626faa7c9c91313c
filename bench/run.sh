#!/usr/bin/env bash
# Every benchmark of bench/, one after the other (the README's Performance table):
#   bash bench/run.sh [--json] [--min-time S]   throughput (workloads 1-4), then bench/bake.sh (4-5)
# With --json, one JSON object {"throughput": {...}, "bake": {...}} on stdout.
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
  echo "{\"throughput\": $throughput, \"bake\": $bake}"
else
  "$dir/throughput" tests/data "$@"
  echo
  BUILD_DIR="$dir" bash bench/bake.sh cpu gpu
fi
