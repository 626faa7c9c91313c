#!/usr/bin/env bash
# Blender plays what chainshift writes (issue 14 item 3, in part): retargets three bundled pairs
# (an FBX clip file onto CesiumMan as .glb, the CMU BVH onto RobotExpressive as .glb with its 14
# clips, the Fox's Run onto the Wolf as .gltf), imports each output in Blender (`blender -b`) and
# compares the new action's pose at five key times with numpy forward kinematics of the file, to
# 1e-4 of height (scripts/blender_pose_check.py). Usage: scripts/blender_pose_check.sh [BUILD_DIR]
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
"$build/chainshift" retarget "$data/cmu_01_01.bvh" "$data/RobotExpressive.glb" -o "$out/cmu_on_robot.glb" >/dev/null
"$build/chainshift" retarget "$data/Fox.glb" "$data/quaternius/Wolf.glb" -o "$out/run_on_wolf.gltf" --clip Run >/dev/null
status=0
nice -n 10 "$python" scripts/blender_pose_check.py "$out/walk_on_cesium.glb" 'Rig_Medium|Rig_Medium|Walking_A_Rig_Medium' || status=1
nice -n 10 "$python" scripts/blender_pose_check.py "$out/cmu_on_robot.glb" cmu_01_01 || status=1
nice -n 10 "$python" scripts/blender_pose_check.py "$out/run_on_wolf.gltf" Run || status=1
exit $status
