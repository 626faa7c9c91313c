#!/usr/bin/env bash
# Configures (once) and builds into build/ (or $1), incrementally, printing CMake's own progress.
# Extra arguments go to cmake's configure step. BUILD_TARGET="NAME..." builds only those targets (and
# what they need); by default everything (library, CLI, tests, benchmarks) is built.
# Compiler output is cached by ccache when it is installed, in CCACHE_DIR (default: a folder
# outside the clone, /var/cache/chainshift-ccache, or ~/.cache/chainshift-ccache when that one is
# not writable), so a fresh clone rebuilds from the cache.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-build}
shift || true
if command -v ccache >/dev/null; then
  if [ -z "${CCACHE_DIR:-}" ]; then
    CCACHE_DIR=/var/cache/chainshift-ccache
    mkdir -p "$CCACHE_DIR" 2>/dev/null && [ -w "$CCACHE_DIR" ] || CCACHE_DIR=${HOME:-/tmp}/.cache/chainshift-ccache
  fi
  export CCACHE_DIR
  # Paths inside the clone hash as relative paths, so another clone (another folder) hits the cache.
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
  export CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-true}
  mkdir -p "$CCACHE_DIR"
  echo "build: compiler cache ccache in $CCACHE_DIR"
elif [ "${CI:-}" = "true" ]; then
  echo "build: CI=true and ccache is not installed (scripts/setup.sh installs it)" >&2
  exit 1
else
  echo "build: ccache not installed, compiling without a cache (scripts/setup.sh installs it)"
fi
if [ ! -f "$dir/CMakeCache.txt" ]; then
  echo "build: configuring $dir (cmake -S . -B $dir -DCMAKE_BUILD_TYPE=Release $*)"
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@"
fi
jobs=$(nproc)
[ "$jobs" -gt 0 ] || jobs=1
if [ -n "${BUILD_TARGET:-}" ]; then
  read -ra targets <<<"$BUILD_TARGET"
  echo "build: cmake --build $dir --target ${targets[*]} -j$jobs"
  cmake --build "$dir" --target "${targets[@]}" -j"$jobs"
else
  echo "build: cmake --build $dir -j$jobs (everything: library, CLI, tests, benchmarks, examples)"
  cmake --build "$dir" -j"$jobs"
fi
