#!/usr/bin/env bash
# The test command: installs the Debian packages, builds, and runs every test (ctest).
# On a machine without a GPU the GL tests run on Mesa's llvmpipe through headless EGL.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build_dir=${BUILD_DIR:-build}
[ "${SANITIZE:-0}" = 1 ] && build_dir=${BUILD_DIR:-build-asan}
ctest --test-dir "$build_dir" --output-on-failure -j "${JOBS:-2}" --timeout 600
