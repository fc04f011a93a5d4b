#!/usr/bin/env bash
# The CPU backend's crossing sweep against the same backend driven pass by pass with whole
# volumes (engine_bench --pass-by-pass), warm median, cold first job and peak RSS, and whole
# `voxelize --local ... -o x.binvox` processes (wall time and peak RSS from /usr/bin/time).
# usage: bench/sweep_vs_passes.sh [MESH_DIR] > table.md   (MESH_DIR: ../shared/data/meshes)
set -euo pipefail
cd "$(dirname "$0")/.."
meshes=${1:-../shared/data/meshes}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| mesh | res | path | warm median ms | cold ms | peak RSS MiB |"
echo "|---|---|---|---|---|---|"
for mesh in bun_zipper 2CylinderEngine teapot; do
  for res in 256 1024; do
    for path in sweep pass-by-pass; do
      flags=()
      [ "$path" = pass-by-pass ] && flags=(--pass-by-pass)
      ./build/bench/engine_bench "$meshes/$mesh.obj" -r "$res" --backend cpu --repeat 7 --json \
        "${flags[@]}" > "$out/r.json"
      python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
print("| %s | %s | %s | %.1f | %.1f | %.0f |" % (sys.argv[2], r["resolution"], sys.argv[3],
      r["median_ms"]["total"], r["cold_ms"], r["peak_rss_mib"]))' "$out/r.json" "$mesh" "$path"
    done
  done
done
echo
echo "| process | wall s | peak RSS MiB |"
echo "|---|---|---|"
for mesh in bun_zipper 2CylinderEngine; do
  for i in 1 2 3; do
    /usr/bin/time -f "%e %M" -o "$out/time" ./build/client/voxelize --local "$meshes/$mesh.obj" \
      -r 1024 -o "$out/x.binvox" --backend cpu --quiet
    read -r wall kb < "$out/time"
    echo "| voxelize --local $mesh.obj -r 1024 -o x.binvox --backend cpu (run $i) | $wall | $((kb / 1024)) |"
  done
done
