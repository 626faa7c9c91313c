#!/usr/bin/env bash
# Installs what chainshift needs on Debian 12, only what is missing (fast on a second run).
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make libglm-dev libtinygltf-dev nlohmann-json3-dev libcli11-dev googletest libgtest-dev
          libbenchmark-dev libassimp-dev libvulkan-dev mesa-vulkan-drivers glslang-tools vulkan-validationlayers time ccache
          blender python3-numpy)  # blender: the FBX test-data script and the Blender pose check (CTest blender_pose_check)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  echo "setup: installed"
else
  echo "setup: every package is installed"
fi
