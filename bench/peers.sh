#!/usr/bin/env bash
# Peers on this machine: OpenVDB's mesh-to-volume (python3-openvdb) and Open3D's VoxelGrid
# (python3-open3d), run on the same meshes and grids as ours in one script, scored against the
# generalized-winding-number truth (../shared/tools/voxeval) at 128^3.
# usage: bench/peers.sh [OUT_DIR]   (needs: apt-get install python3-openvdb python3-open3d)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-bench/out/peers}
mkdir -p "$out"
res=${RES:-128}
python=${PYTHON:-/usr/bin/python3}
shared=../shared/data/meshes
if [ ! -x build/voxeval/voxeval-truth ]; then
  make -s -C ../shared/tools/voxeval BUILD="$(pwd)/build/voxeval" -j2 > /dev/null
fi
: > "$out/results.jsonl"
for name in bunny bun_zipper spider 2CylinderEngine; do
  mesh=$shared/$name.obj
  stats=$(./build/client/voxelize "$mesh" -o "$out/$name.solid.binvox" -r "$res" --local --backend cpu --stats --quiet)
  ./build/client/voxelize "$mesh" -o "$out/$name.surface.binvox" -r "$res" --local --backend cpu --mode surface --quiet
  read -r tx ty tz <<< "$(sed -n 3p "$out/$name.solid.binvox" | cut -d' ' -f2-)"
  scale=$(sed -n 4p "$out/$name.solid.binvox" | cut -d' ' -f2)
  build/voxeval/voxeval-truth "$mesh" --dim "$res" --translate "$tx" "$ty" "$tz" --scale "$scale" \
    -o "$out/$name.truth.binvox" > /dev/null 2>&1
  "$python" bench/peers.py "$mesh" "$out/$name.truth.binvox" "$out/$name.solid.binvox" "$out/$name.surface.binvox" |
    "$python" -c 'import json,sys; r=json.load(sys.stdin); s=json.loads(sys.argv[2]); r.update(mesh=sys.argv[1], ours_ms=s["ms"]["voxelize"]); print(json.dumps(r))' \
      "$name" "$stats" >> "$out/results.jsonl"
done
"$python" - "$out/results.jsonl" > "$out/peers.md" <<'PY'
import json, sys
print("| mesh | ours (solid): ms, IoU vs truth | OpenVDB level set (solid): ms, IoU vs truth | Open3D VoxelGrid (surface): ms, voxels, IoU vs our surface |")
print("|---|---|---|---|")
for line in open(sys.argv[1]):
    r = json.loads(line)
    v, o = r["openvdb"], r["open3d"]
    o3d = o["skipped"] if "skipped" in o else "%.0f, %d, %.4f" % (o["ms"], o["surface"], o["surface_iou_vs_ours"])
    print("| %s | %.1f, %.4f | %.1f, %.4f | %s |" % (
        r["mesh"], r["ours_ms"], r["ours_solid_iou"], v["ms"], v["solid_iou"], o3d))
PY
cat "$out/peers.md"
