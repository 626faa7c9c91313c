#!/usr/bin/env bash
# The frame rate of `chainshift view` (src/view): CesiumMan (skinned, 19 joints) -> rigify_human
# (skinned, 67 joints), both drawn every frame by the preview renderer at the window's size, the
# panel drawn by ImGui, presented to a virtual X display (xvfb-run) on the Vulkan device the window
# picks (lavapipe on a machine without a GPU). Prints the `view: N frames ... frames per second`
# line of the window's `bench` script action.
#   bench/view_bench.sh CHAINSHIFT_EXE [--frames N] [--size WxH] [--samples N]   (default 300 frames, 1280x720, view's default MSAA)
set -euo pipefail
exe=${1:?usage: view_bench.sh CHAINSHIFT_EXE [--frames N] [--size WxH] [--samples N]}
shift
frames=300
size=1280x720
samples=
while [ $# -gt 0 ]; do
  case "$1" in
    --frames) frames=$2; shift 2 ;;
    --size) size=$2; shift 2 ;;
    --samples) samples=$2; shift 2 ;;
    *) echo "view_bench: unknown argument $1" >&2; exit 2 ;;
  esac
done
command -v xvfb-run >/dev/null || { echo "view_bench: xvfb-run not installed (package xvfb)" >&2; exit 1; }
data=$(cd "$(dirname "$0")/../tests/data" && pwd)
script=$(mktemp)
trap 'rm -f "$script"' EXIT
# A few frames first: the pipelines are compiled and the caches warm before the timing starts.
printf 'advance 5\nbench %d\nquit\n' "$frames" >"$script"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/chainshift-xdg}
mkdir -p "$XDG_RUNTIME_DIR"
xvfb-run -a -s "-screen 0 ${size}x24" "$exe" view "$data/cesiumman/CesiumMan.gltf" "$data/rigify_human.glb" \
  --size "$size" ${samples:+--samples "$samples"} --script "$script" | grep '^view: '
