#!/usr/bin/env bash
# The main job on the bundled sample data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh build >/dev/null
mkdir -p out
./build/chainshift retarget tests/data/cmu_01_01.bvh tests/data/RobotExpressive.glb -o out/cmu_01_01_on_robot.glb
./build/chainshift inspect out/cmu_01_01_on_robot.glb --clip cmu_01_01
