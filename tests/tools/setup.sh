#!/bin/sh
# Install the Node tooling used by the tests (Khronos gltf-validator).
# Idempotent: does nothing when node_modules/gltf-validator already exists.
# Installs nodejs/npm with apt-get when `node` is not on PATH.
set -eu
cd "$(dirname "$0")"

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    echo "setup.sh: node/npm not found, installing nodejs and npm with apt-get" >&2
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends nodejs npm
fi

if [ -f node_modules/gltf-validator/package.json ]; then
    exit 0
fi

npm install --no-audit --no-fund
