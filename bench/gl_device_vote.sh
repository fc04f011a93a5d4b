#!/usr/bin/env bash
# The GL backend's vote on the device against its pass-by-pass path (every pass's slicemaps read
# back and voted on the host: engine_bench --pass-by-pass), back to back per mesh and resolution:
# warm median and per-stage times, the bytes read back per job, cold first job and peak RSS.
# usage: bench/gl_device_vote.sh [MESH_DIR] [REPEAT] > table.md   (../shared/data/meshes, 3)
set -euo pipefail
cd "$(dirname "$0")/.."
meshes=${1:-../shared/data/meshes}
repeat=${2:-3}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| mesh | res | path | warm median ms | prep | draw | vote | readback | read back MiB | cold ms | peak RSS MiB |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for mesh in bun_zipper 2CylinderEngine; do
  for res in 256 1024; do
    for path in device pass-by-pass; do
      flags=()
      [ "$path" = pass-by-pass ] && flags=(--pass-by-pass)
      ./build/bench/engine_bench "$meshes/$mesh.obj" -r "$res" --backend gl --repeat "$repeat" \
        --json "${flags[@]}" > "$out/r.json"
      python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
m = r["median_ms"]
print("| %s | %s | %s | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.0f |" % (
      sys.argv[2], r["resolution"], sys.argv[3], m["total"], m.get("prep", 0), m.get("draw", 0),
      m.get("vote", 0), m.get("readback", 0), r["readback_bytes"] / 2**20, r["cold_ms"],
      r["peak_rss_mib"]))' "$out/r.json" "$mesh" "$path"
    done
  done
done
