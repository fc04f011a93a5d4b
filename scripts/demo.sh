#!/usr/bin/env bash
# The main job: installs, builds, voxelizes the bundled mesh data/spot.obj and writes
# out/spot.binvox. (Through the gRPC server once the service lands; in-process until then.)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
mkdir -p out
./build/client/voxelize --local data/spot.obj -o out/spot.binvox -r 256 --stats
echo "wrote $(pwd)/out/spot.binvox"
