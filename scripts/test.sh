#!/usr/bin/env bash
# Builds and runs the whole test suite through CTest. Extra arguments go to cmake's configure step.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${BUILD_DIR:-build}
echo "setup: checking the Debian packages chainshift needs (installs only what is missing)"
bash scripts/setup.sh
echo "setup: the Khronos glTF validator, for the tests that check written files (tests/tools)"
bash tests/tools/setup.sh
bash scripts/build.sh "$dir" "$@"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/chainshift-xdg}
mkdir -p "$XDG_RUNTIME_DIR"
echo "test: ctest --test-dir $dir -j$(nproc)"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
ctest --test-dir "$dir" --output-on-failure -j"$(nproc)" | tee "$log"
# Under CI=true nothing may be skipped silently: a skipped test fails the run.
if [ "${CI:-}" = "true" ] && grep -q "(Skipped)" "$log"; then
  echo "test: CI=true and tests were skipped (listed above)" >&2
  exit 1
fi
