#!/usr/bin/env bash
# The winding vote's cost beside the leak-aware vote's, in one run: engine_bench (CPU backend,
# warm median of --repeat runs) per mesh and resolution, both votes back to back.
# usage: bench/winding_cost.sh [RESOLUTIONS] [MESHES]
#        (defaults: "128 256 1024", bun_zipper elephant-with-holes mountain test_nm from
#        ../shared/data/meshes). Prints a markdown table (docs/benchmarks.md quotes it).
set -euo pipefail
cd "$(dirname "$0")/.."
resolutions=${1:-"128 256 1024"}
meshes=${2:-"bun_zipper elephant-with-holes mountain test_nm"}
dir=${MESH_DIR:-../shared/data/meshes}
repeat=${REPEAT:-3}
echo "| mesh | res | leak-aware ms | winding ms | ratio | winding stage ms | evaluations | voxels decided | peak RSS MiB (leak-aware / winding) |"
echo "|---|---|---|---|---|---|---|---|---|"
for mesh in $meshes; do
  for res in $resolutions; do
    la=$(./build/bench/engine_bench "$dir/$mesh.obj" -r "$res" --backend cpu --vote leak-aware --repeat "$repeat" --json 2>/dev/null)
    wn=$(./build/bench/engine_bench "$dir/$mesh.obj" -r "$res" --backend cpu --vote winding --repeat "$repeat" --json 2>/dev/null)
    /usr/bin/python3 - "$mesh" "$res" "$la" "$wn" <<'EOF'
import json, sys
mesh, res, la, wn = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), json.loads(sys.argv[4])
a, b = la["median_ms"]["total"], wn["median_ms"]["total"]
print(f"| {mesh} | {res} | {a:.1f} | {b:.1f} | {b / a:.1f}x | {wn['median_ms'].get('winding', 0):.1f} | "
      f"{wn['winding_evaluations']:,} | {wn['winding_voxels']:,} | "
      f"{la['peak_rss_mib']:.0f} / {wn['peak_rss_mib']:.0f} |")
EOF
  done
done
