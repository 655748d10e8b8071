#!/usr/bin/env bash
# Installs the Debian 12 packages odil builds and runs with. Idempotent; needs root (or sudo).
set -euo pipefail
PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev libopen3d-dev
  libmujoco-dev libqhull-dev libegl-dev libegl-mesa0 libgl-dev libgl1-mesa-dri libosmesa6-dev
  liborocos-kdl-dev liburdfdom-dev libompl-dev libfcl-dev libnlopt-dev libnlopt-cxx-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libavformat-dev libavcodec-dev libswscale-dev libavutil-dev chromium
  nodejs clang-14 libclang-rt-14-dev libomp-dev
)
# The learned-matcher reference test (docs/learned-matcher.md) runs the ONNX models with the npm
# package onnxruntime-node, pinned in tests/reference/package-lock.json. Guarded: skipped (the
# test then skips with a message) when node/npm are absent. npm is not in PACKAGES: some nodejs
# builds (NodeSource's) ship npm themselves and conflict with Debian's npm package, which is
# installed only if no npm came with nodejs.
install_reference_npm() {
  local dir
  dir="$(cd "$(dirname "$0")/.." && pwd)/tests/reference"
  if command -v node >/dev/null 2>&1 && ! command -v npm >/dev/null 2>&1; then
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends npm ||
      echo "install-deps: could not install npm"
  fi
  if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    echo "install-deps: node/npm not found; the ONNX reference test will skip"
    return 0
  fi
  if (cd "$dir" && node -e "require('onnxruntime-node')" >/dev/null 2>&1); then
    echo "install-deps: onnxruntime-node already installed in tests/reference"
    return 0
  fi
  echo "install-deps: npm ci in tests/reference"
  (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error) ||
    echo "install-deps: npm ci failed; the ONNX reference test will skip"
}
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} Debian packages already installed"
  install_reference_npm
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
install_reference_npm
