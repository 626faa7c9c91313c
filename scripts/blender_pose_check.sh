#!/usr/bin/env bash
# Blender plays what chainshift writes (issue 14 item 3): bakes the bundled pairs (the CMU BVH and
# the Fox's three clips onto CesiumMan, RobotExpressive and the Wolf) as .glb, .gltf and .bvh, and
# retargets an FBX clip file onto CesiumMan; then imports every output in one headless Blender
# session (its glTF and BVH importers) and compares each new action's pose at five key times with
# numpy forward kinematics of the file, to 1e-4 of height, plus bones, action, frame range, BVH
# frame rate and glTF meshes and materials (scripts/blender_pose_check.py).
# Usage: scripts/blender_pose_check.sh [BUILD_DIR]
# Exit 0: all agree; 1: a pose differs or a step failed; 2: no blender (a failure under CI=true).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
if ! command -v blender >/dev/null; then
  echo "blender_pose_check: blender is not installed (apt-get install blender)"
  [ "${CI:-}" = "true" ] && exit 1
  exit 2
fi
python=python3
[ -x /usr/bin/python3 ] && /usr/bin/python3 -c "import numpy" 2>/dev/null && python=/usr/bin/python3
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
data=tests/data
"$build/chainshift" retarget "$data/fbx/kaykit_movement_cm_z.fbx" "$data/cesiumman/CesiumMan.gltf" -o "$out/walk_on_cesium.glb" \
  --clip 'Rig_Medium|Rig_Medium|Walking_A_Rig_Medium' >/dev/null
reports=()
for format in glb gltf bvh; do
  "$build/chainshift" bake --source "$data/cmu_01_01.bvh" "$data/Fox.glb" \
    --target "$data/cesiumman/CesiumMan.gltf" "$data/RobotExpressive.glb" "$data/quaternius/Wolf.glb" \
    --out "$out/$format" --format "$format" --json "$out/$format.json" >/dev/null
  reports+=(--report "$out/$format.json")
done
nice -n 10 "$python" scripts/blender_pose_check.py "$out/walk_on_cesium.glb:Rig_Medium|Rig_Medium|Walking_A_Rig_Medium" "${reports[@]}"
