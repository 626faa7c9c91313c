#!/usr/bin/env bash
# The frame rate of `chainshift view` (src/view): CesiumMan (skinned, 19 joints) -> rigify_human
# (skinned, 67 joints), both drawn every frame by the preview renderer at the window's size, the
# panel drawn by ImGui, presented to a virtual X display (xvfb-run) on the Vulkan device the window
# picks (lavapipe on a machine without a GPU). Prints the `view: N frames ... frames per second`
# line of the window's `bench` script action (where a frame goes on the window's side), then the
# CPU time the virtual display server itself spent per frame drawn: with a software Vulkan driver
# (lavapipe, Mesa 22.3) every presented frame is sent to it as an XPutImage over its socket.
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
command -v Xvfb >/dev/null || { echo "view_bench: Xvfb not installed (package xvfb)" >&2; exit 1; }
data=$(cd "$(dirname "$0")/../tests/data" && pwd)
script=$(mktemp)
trap 'rm -f "$script"' EXIT
# A few frames first: the pipelines are compiled and the caches warm before the timing starts.
printf 'play\nadvance 5\nbench %d\nquit\n' "$frames" >"$script"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/chainshift-xdg}
mkdir -p "$XDG_RUNTIME_DIR"
# Our own Xvfb (not xvfb-run): its CPU time is read from /proc at the end.
displayfile=$(mktemp)
trap 'rm -f "$script" "$displayfile"; [ -n "${xvfb:-}" ] && kill "$xvfb" 2>/dev/null' EXIT
Xvfb -displayfd 3 -screen 0 "${size}x24" -nolisten tcp 3>"$displayfile" >/dev/null 2>&1 &
xvfb=$!
for _ in $(seq 100); do [ -s "$displayfile" ] && break; sleep 0.05; done
[ -s "$displayfile" ] || { echo "view_bench: Xvfb did not start" >&2; exit 1; }
ticks() { awk '{print $14 + $15}' "/proc/$xvfb/stat"; }
before=$(ticks)
out=$(DISPLAY=":$(head -1 "$displayfile")" "$exe" view "$data/cesiumman/CesiumMan.gltf" "$data/rigify_human.glb" \
  --size "$size" ${samples:+--samples "$samples"} --script "$script")
after=$(ticks)
grep '^view: ' <<<"$out"
echo "$out" | awk -v t=$((after - before)) -v hz="$(getconf CLK_TCK)" -v n=$((frames + 5)) \
  '/^view: / { printf "display server (Xvfb): %.2f ms of CPU per frame drawn (%d frames, the whole run)\n", 1000.0 * t / hz / n, n; exit }'
