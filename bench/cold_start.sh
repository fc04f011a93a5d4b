#!/usr/bin/env bash
# A fresh process's first job against the same engine warm: RUNS fresh `engine_bench` processes
# per mesh (CPU backend, slabs streamed to a sink as the server does, so no volume is held),
# each reporting its cold first job and the median of 5 warm jobs after it.
# usage: bench/cold_start.sh [MESH_DIR] [RES] [RUNS] > table.md   (../shared/data/meshes, 1024, 5)
# ENGINE_BENCH=path runs another build's engine_bench (e.g. the previous commit's, side by side).
set -euo pipefail
cd "$(dirname "$0")/.."
meshes=${1:-../shared/data/meshes}
res=${2:-1024}
runs=${3:-5}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| mesh | res | cold ms (each fresh process) | warm median ms | cold / warm, median | peak RSS MiB |"
echo "|---|---|---|---|---|---|"
for mesh in bun_zipper 2CylinderEngine teapot; do
  : > "$out/runs.jsonl"
  for _ in $(seq "$runs"); do
    "${ENGINE_BENCH:-./build/bench/engine_bench}" "$meshes/$mesh.obj" -r "$res" --backend cpu --repeat 5 --streamed \
      --json >> "$out/runs.jsonl"
    echo >> "$out/runs.jsonl"
  done
  python3 -c '
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
cold = [r["cold_ms"] for r in runs]
warm = [r["median_ms"]["total"] for r in runs]
ratio = statistics.median(c / w for c, w in zip(cold, warm))
print("| %s | %s | %s | %.1f | %.2f | %.0f |" % (sys.argv[2], runs[0]["resolution"],
      " ".join("%.0f" % c for c in cold), statistics.median(warm), ratio,
      max(r["peak_rss_mib"] for r in runs)))' "$out/runs.jsonl" "$mesh"
done
