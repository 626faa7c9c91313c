#!/usr/bin/env bash
# `chainshift bake` with files in and out, once per device (cpu, gpu):
# 1. (issue 6, workload 5) every bundled clip file onto every bundled humanoid: clips per second,
#    jobs, wall time and peak memory (maximum resident set size from /usr/bin/time -v);
# 2. (workload 4 through the command) 1, 10, 100 and 1000 jobs: that many links to
#    cesiumman_walk.bvh (48 frames) onto CesiumMan.gltf, BVH output, so the fixed cost per job and
#    per run (process start, device, reading the target) shows.
#   bash bench/bake.sh [--json] [cpu gpu ...]      (BUILD_DIR=build by default)
# With --json the tables go to stderr and stdout gets one JSON object {"bake": [...], "scaling": [...]}.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${BUILD_DIR:-build}
json=0
devices=()
for a in "$@"; do
  if [ "$a" = --json ]; then json=1; else devices+=("$a"); fi
done
[ ${#devices[@]} -eq 0 ] && devices=(cpu gpu)
if [ $json -eq 1 ]; then exec 3>&2; else exec 3>&1; fi
bake_json=()
scaling_json=()
bash scripts/setup.sh >/dev/null
bash scripts/build.sh "$dir" >/dev/null
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp/chainshift-xdg}
mkdir -p "$XDG_RUNTIME_DIR"

data=tests/data
sources=("$data"/cmu_01_01.bvh "$data"/cesiumman_walk.bvh "$data"/fox_run.bvh "$data"/Fox.glb
         "$data"/KayKit_Rig_Medium_MovementBasic.glb "$data"/RobotExpressive.glb "$data"/rigify_basic_human_tpose_cm.glb
         "$data"/rigify_human.glb "$data"/cesiumman/CesiumMan.gltf)
targets=("$data"/cesiumman/CesiumMan.gltf "$data"/rigify_human.glb "$data"/rigify_basic_human_tpose_cm.glb
         "$data"/RobotExpressive.glb "$data"/kaykit_mannequin/manny_med_mod.gltf)

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '%-4s %6s %6s %8s %10s %12s %s\n' device jobs clips frames "wall s" "clips/s" "peak RSS MiB" >&3
for device in "${devices[@]}"; do
  out="$work/$device"
  status=0
  /usr/bin/time -v -o "$work/time.txt" "$dir/chainshift" bake --source "${sources[@]}" --target "${targets[@]}" \
    --out "$out" --json "$work/report.json" --device "$device" >"$work/log.txt" 2>&1 || status=$?
  if [ $status -ne 0 ]; then
    echo "bench/bake.sh: bake --device $device failed (exit $status):" >&2
    tail -20 "$work/log.txt" >&2
    exit 1
  fi
  wall=$(sed -n 's/.*Elapsed (wall clock) time (h:mm:ss or m:ss): //p' "$work/time.txt" |
         awk -F: '{ s = 0; for (i = 1; i <= NF; i++) s = s * 60 + $i; print s }')
  rss_kb=$(sed -n 's/.*Maximum resident set size (kbytes): //p' "$work/time.txt")
  jobs=$(grep -o '"ok":' "$work/report.json" | wc -l)
  clips=$(grep -o '"frames":' "$work/report.json" | wc -l)
  frames=$(grep -o '"frames": *[0-9]*' "$work/report.json" | awk '{ s += $2 } END { print s }')
  awk -v d="$device" -v j="$jobs" -v c="$clips" -v f="$frames" -v w="$wall" -v r="$rss_kb" \
    'BEGIN { printf "%-4s %6d %6d %8d %10.2f %12.1f %.1f\n", d, j, c, f, w, c / w, r / 1024 }' >&3
  grep -m1 '^bake: .* on ' "$work/log.txt" | sed 's/^/     /' >&3
  bake_json+=("$(awk -v d="$device" -v j="$jobs" -v c="$clips" -v f="$frames" -v w="$wall" -v r="$rss_kb" \
    'BEGIN { printf "{\"device\": \"%s\", \"jobs\": %d, \"clips\": %d, \"frames\": %d, \"wall_s\": %.3f, \"clips_per_s\": %.2f, \"peak_rss_mib\": %.1f}", d, j, c, f, w, c / w, r / 1024 }')")
  rm -rf "$out"
done

echo >&3
echo "batch scaling through bake: N links to cesiumman_walk.bvh -> CesiumMan.gltf, --format bvh" >&3
printf '%-4s %6s %10s %14s %18s\n' device jobs "wall ms" "frames/s" "ms per extra job" >&3
mkdir -p "$work/links"
for n in 1 10 100 1000; do
  for ((k = $(ls "$work/links" | wc -l); k < n; k++)); do ln -s "$PWD/$data/cesiumman_walk.bvh" "$work/links/$(printf 's%04d' "$k").bvh"; done
done
for device in "${devices[@]}"; do
  previous_ms=""
  previous_n=0
  for n in 1 10 100 1000; do
    rm -rf "$work/scale" "$work/src"
    mkdir -p "$work/src"
    for ((k = 0; k < n; k++)); do ln -s "$work/links/$(printf 's%04d' "$k").bvh" "$work/src/"; done
    start=$(date +%s%N)
    "$dir/chainshift" bake --source "$work/src" --target "$data/cesiumman/CesiumMan.gltf" --out "$work/scale" \
      --format bvh --device "$device" >"$work/log.txt" 2>&1 || { tail -5 "$work/log.txt" >&2; exit 1; }
    ms=$(( ($(date +%s%N) - start) / 1000000 ))
    extra="-"
    [ -n "$previous_ms" ] && extra=$(awk -v a="$ms" -v b="$previous_ms" -v n="$n" -v p="$previous_n" 'BEGIN { printf "%.3f", (a - b) / (n - p) }')
    awk -v d="$device" -v n="$n" -v ms="$ms" -v e="$extra" 'BEGIN { printf "%-4s %6d %10d %14.0f %18s\n", d, n, ms, n * 48 / (ms / 1000), e }' >&3
    scaling_json+=("{\"device\": \"$device\", \"jobs\": $n, \"wall_ms\": $ms, \"ms_per_extra_job\": $([ "$extra" = - ] && echo null || echo "$extra")}")
    previous_ms=$ms
    previous_n=$n
  done
done
if [ $json -eq 1 ]; then
  join() { local IFS=,; echo "$*"; }
  echo "{\"bake\": [$(join "${bake_json[@]}")], \"scaling\": [$(join "${scaling_json[@]}")]}"
fi
