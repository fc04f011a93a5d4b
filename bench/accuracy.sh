#!/usr/bin/env bash
# Accuracy against winding-number truth: every mesh of a folder at 128^3, five method variants.
# usage: [BACKEND=gl|cpu] [ACCURACY_DOC=docs/accuracy.md] bench/accuracy.sh [MESH_DIR] [RESOLUTION]
#        (defaults: gl, docs/accuracy.md, ../shared/data/meshes, 128)
# Needs the build (scripts/build.sh) and the voxeval instrument (VOXEVAL_SRC, default
# ../shared/tools/voxeval; built into build/voxeval). Writes docs/accuracy.md and
# build/accuracy/results.jsonl.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh_dir=${1:-../shared/data/meshes}
res=${2:-128}
backend=${BACKEND:-gl}
voxeval_src=${VOXEVAL_SRC:-../shared/tools/voxeval}
out=build/accuracy-$backend
mkdir -p "$out"
if [ ! -x build/voxeval/voxeval-truth ]; then
  make -s -C "$voxeval_src" BUILD="$(pwd)/build/voxeval" -j2 >/dev/null
fi

# name | voxelize flags (the vote named in each: the default is winding)
variants=(
  "winding|--method grouped --vote winding"
  "grouped|--method grouped --vote leak-aware"
  "traditional|--method traditional --vote leak-aware"
  "paper-grouped|--method grouped --grouping components --vote plain"
  "paper-traditional|--method traditional --vote plain"
)

: > "$out/results.jsonl"
for mesh in "$mesh_dir"/*.obj; do
  name=$(basename "$mesh" .obj)
  first=""
  for v in "${variants[@]}"; do
    label=${v%%|*}
    flags=${v#*|}
    grid="$out/$name.$label.binvox"
    # shellcheck disable=SC2086
    stats=$(./build/client/voxelize --local "$mesh" -o "$grid" -r "$res" --backend "$backend" $flags --stats)
    if [ -z "$first" ]; then
      first=$grid
      read -r tx ty tz <<< "$(sed -n 3p "$grid" | cut -d' ' -f2-)"
      scale=$(sed -n 4p "$grid" | cut -d' ' -f2)
      dim=$(sed -n 2p "$grid" | cut -d' ' -f2)
      build/voxeval/voxeval-truth "$mesh" --dim "$dim" --translate "$tx" "$ty" "$tz" --scale "$scale" \
        -o "$out/$name.truth.binvox" >/dev/null 2>&1
    fi
    python3 bench/binvox_compare.py "$out/$name.truth.binvox" "$grid" |
      python3 -c "import json,sys; r=json.load(sys.stdin); s=json.loads(sys.argv[1]); r.update(mesh=sys.argv[2], variant=sys.argv[3], groups=s['groups'], open_groups=s['open_groups'], backend=s['backend'], winding_evaluations=s.get('winding_evaluations', 0), winding_voxels=s.get('winding_voxels', 0)); print(json.dumps(r))" \
        "$stats" "$name" "$label" >> "$out/results.jsonl"
  done
  echo "accuracy: $name done" >&2
done
doc=${ACCURACY_DOC:-docs/accuracy.md}
python3 bench/accuracy_table.py "$out/results.jsonl" "$mesh_dir/README.md" "$res" > "$doc"
echo "wrote $doc" >&2
