#!/usr/bin/env bash
# Builds and runs the whole test suite through CTest. Extra arguments go to cmake's configure step.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${BUILD_DIR:-build}
bash scripts/setup.sh
bash scripts/build.sh "$dir" "$@"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/chainshift-xdg}
mkdir -p "$XDG_RUNTIME_DIR"
ctest --test-dir "$dir" --output-on-failure -j"$(nproc)"
