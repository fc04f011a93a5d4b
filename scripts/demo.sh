#!/usr/bin/env bash
# The main job: installs, builds, starts voxelizer-server on localhost, voxelizes the bundled
# mesh data/spot.obj (Spot the cow, by Keenan Crane, released into the public domain; see
# data/README.md) through it, writes out/spot.binvox and the preview out/spot.png, stops the
# server.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
mkdir -p out
port_file=$(mktemp)
./build/server/voxelizer-server --listen 127.0.0.1:0 --port-file "$port_file" --log-level warn &
server=$!
trap 'kill -TERM $server 2>/dev/null || true; wait $server 2>/dev/null || true; rm -f "$port_file"' EXIT
for _ in $(seq 100); do [ -s "$port_file" ] && break; sleep 0.1; done
[ -s "$port_file" ] || { echo "demo: the server did not start" >&2; exit 1; }
port=$(cat "$port_file")
./build/client/voxelize data/spot.obj -o out/spot.binvox -o out/spot.png -r 256 \
  --server "127.0.0.1:$port"
echo "wrote $(pwd)/out/spot.binvox and $(pwd)/out/spot.png (voxelized by voxelizer-server on 127.0.0.1:$port)"
