#!/usr/bin/env bash
# Installs what chainshift needs on Debian 12, only what is missing (fast on a second run).
# --fuzz: also clang and its runtime libraries (libFuzzer, ASan, UBSan) for tests/fuzz/run.sh.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make libglm-dev libtinygltf-dev nlohmann-json3-dev libcli11-dev googletest libgtest-dev
          libbenchmark-dev libassimp-dev zlib1g-dev libvulkan-dev mesa-vulkan-drivers glslang-tools vulkan-validationlayers libstb-dev ffmpeg time ccache
          blender python3-numpy chromium libglfw3-dev libimgui-dev xvfb xauth)
# ffmpeg: chainshift preview's GIF/MP4 output; blender: the FBX test-data script and the Blender pose
# check (CTest blender_pose_check); chromium: the headless check of bake --report's page (CTest
# BakeReportChromium.*); libglfw3-dev, libimgui-dev: chainshift view's window; xvfb, xauth: view_tests
# and the view benchmark draw the window on a virtual X display (xvfb-run).
if [ "${1:-}" = "--fuzz" ]; then
  # libFuzzer and the sanitizer runtimes are in libclang-rt-N-dev, only a recommendation of clang-N
  # (N: the version Debian's clang depends on, 14 on Debian 12).
  clang_major=$(apt-cache depends clang 2>/dev/null | sed -n 's/^ *Depends: clang-\([0-9][0-9]*\)$/\1/p' | head -n 1)
  packages+=(clang "libclang-rt-${clang_major:-14}-dev")
fi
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
