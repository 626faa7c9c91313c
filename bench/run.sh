#!/usr/bin/env bash
# Every benchmark of bench/, one after the other (the README's Performance table):
#   bash bench/run.sh [--json] [--min-time S]   throughput (workloads 1-4), then the end-to-end bake (5)
# With --json, throughput prints one JSON object and the bake table follows it.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${BUILD_DIR:-build}
bash scripts/setup.sh >/dev/null
bash scripts/build.sh "$dir" >/dev/null
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/chainshift-xdg}
mkdir -p "$XDG_RUNTIME_DIR"
"$dir/throughput" tests/data "$@"
echo
BUILD_DIR="$dir" bash bench/bake.sh cpu gpu
