#!/usr/bin/env bash
# The main job on the bundled sample data.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh build >/dev/null
./build/chainshift inspect tests/data/RobotExpressive.glb --clip Walking
