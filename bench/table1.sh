#!/usr/bin/env bash
# The paper's Table 1, reproduced at 128^3 on this machine: for meshes with several parts, the
# traditional method (whole mesh, one group), grouped the paper's way (connected components,
# plain vote, one pass per part) and grouped our way (adaptive grouping, leak-aware vote,
# batched passes), each on the GL backend (llvmpipe here) and the CPU backend.
# usage: bench/table1.sh [OUT_DIR]   (default bench/out/table1; needs ../shared/data/meshes)
# Writes OUT_DIR/table1.md (the table docs/benchmarks.md quotes), results.jsonl and table1.png.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-bench/out/table1}
mkdir -p "$out"
shared=../shared/data/meshes
repeat=${REPEAT:-5}
python3 bench/make_parts.py disjoint 64 "$out/spheres64.obj"
python3 bench/make_parts.py chain 16 "$out/chain16.obj"
meshes=("$shared/teapot.obj" "$shared/spider.obj" "$shared/2CylinderEngine.obj" "$shared/human_neutral.obj"
        "$out/spheres64.obj" "$out/chain16.obj")
: > "$out/results.jsonl"
for mesh in "${meshes[@]}"; do
  for backend in gl cpu; do
    while read -r variant flags; do
      # shellcheck disable=SC2086
      ./build/bench/engine_bench "$mesh" -r 128 --backend "$backend" --repeat "$repeat" --json $flags |
        python3 -c 'import json,sys; r=json.load(sys.stdin); r["variant"]=sys.argv[1]; print(json.dumps(r))' "$variant" \
        >> "$out/results.jsonl"
    done <<'VARIANTS'
traditional --method traditional
paper --grouping components --vote plain --no-batching
ours
VARIANTS
  done
done
"${PYTHON:-/usr/bin/python3}" bench/table1_report.py "$out/results.jsonl" "$out/table1.md" "$out/table1.png"
cat "$out/table1.md"
