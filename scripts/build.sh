#!/usr/bin/env bash
# Configures and builds the project into build/ (Release unless BUILD_TYPE says otherwise).
# SANITIZE=1 builds with ASan+UBSan into build-asan/.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${BUILD_DIR:-build}
args=(-DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}")
if [ "${SANITIZE:-0}" = 1 ]; then
  build_dir=${BUILD_DIR:-build-asan}
  args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DVOXEL_SANITIZE=ON)
fi
cmake -S . -B "$build_dir" -G Ninja "${args[@]}"
cmake --build "$build_dir" -j "${JOBS:-$(nproc)}"
