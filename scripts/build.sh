#!/usr/bin/env bash
# Configures and builds the project into build/ (Release unless BUILD_TYPE says otherwise).
# SANITIZE=1 builds with ASan+UBSan into build-asan/, SANITIZE=thread with TSan into build-tsan/.
# TARGETS="a b" builds only those targets; CMAKE_ARGS adds configure options (the Dockerfile
# builds the three programs with -DVOXEL_BUILD_TESTS=OFF).
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${BUILD_DIR:-build}
args=(-DCMAKE_BUILD_TYPE="${BUILD_TYPE:-Release}")
case "${SANITIZE:-0}" in
  0) ;;
  1)
    build_dir=${BUILD_DIR:-build-asan}
    args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DVOXEL_SANITIZE=ON)
    ;;
  thread)
    build_dir=${BUILD_DIR:-build-tsan}
    args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DVOXEL_SANITIZE=thread)
    ;;
  *) echo "build.sh: SANITIZE must be 0, 1 (ASan+UBSan) or thread (TSan), got '$SANITIZE'" >&2; exit 2 ;;
esac
# shellcheck disable=SC2206
args+=(${CMAKE_ARGS:-})
cmake -S . -B "$build_dir" -G Ninja "${args[@]}"
targets=()
for t in ${TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build_dir" -j "${JOBS:-$(nproc)}" "${targets[@]}"
