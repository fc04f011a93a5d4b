#!/usr/bin/env bash
# Cost against the number of parts: k = 1..512 closed parts, disjoint spheres and interpenetrating
# chains of tori (bench/make_parts.py), at 128^3, grouped with and without pass batching, on the
# CPU and GL backends. The paper's cost grows linearly with the parts; batching packs parts whose
# boxes do not overlap into one pass.
# usage: bench/parts_scaling.sh [OUT_DIR]   (default bench/out/parts)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-bench/out/parts}
mkdir -p "$out"
repeat=${REPEAT:-3}
: > "$out/results.jsonl"
for kind in disjoint chain; do
  for k in 1 2 4 8 16 32 64 128 256 512; do
    mesh=$out/$kind$k.obj
    python3 bench/make_parts.py "$kind" "$k" "$mesh"
    for backend in cpu gl; do
      for batching in batched unbatched; do
        flags=()
        [ $batching = unbatched ] && flags=(--no-batching)
        ./build/bench/engine_bench "$mesh" -r 128 --backend "$backend" --repeat "$repeat" --json "${flags[@]}" |
          python3 -c 'import json,sys; r=json.load(sys.stdin); r.update(kind=sys.argv[1], parts=int(sys.argv[2]), batching=sys.argv[3]); print(json.dumps(r))' \
            "$kind" "$k" "$batching" >> "$out/results.jsonl"
      done
    done
  done
done
"${PYTHON:-/usr/bin/python3}" bench/parts_report.py "$out/results.jsonl" "$out/parts.md" "$out/parts.png"
cat "$out/parts.md"
