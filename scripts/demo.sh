#!/usr/bin/env bash
# The main job on the bundled sample data: builds only the library and the chainshift command
# (build/chainshift), then retargets the CMU mocap clip onto RobotExpressive.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "setup: checking the Debian packages chainshift needs (installs only what is missing)"
bash scripts/setup.sh
if [ -x build/chainshift ]; then
  echo "build: the library and build/chainshift (only what changed is rebuilt)"
else
  echo "build: the library and build/chainshift; a first build takes about 4 minutes of CPU time (2-6 min on 2 cores), much less with a warm ccache"
fi
start=$(date +%s)
BUILD_TARGET=chainshift bash scripts/build.sh build
echo "build: done in $(( $(date +%s) - start )) s; the command is $(pwd)/build/chainshift"
mkdir -p out
echo "run: build/chainshift retarget tests/data/cmu_01_01.bvh tests/data/RobotExpressive.glb -o out/cmu_01_01_on_robot.glb"
./build/chainshift retarget tests/data/cmu_01_01.bvh tests/data/RobotExpressive.glb -o out/cmu_01_01_on_robot.glb
echo "run: build/chainshift inspect out/cmu_01_01_on_robot.glb --clip cmu_01_01"
./build/chainshift inspect out/cmu_01_01_on_robot.glb --clip cmu_01_01
