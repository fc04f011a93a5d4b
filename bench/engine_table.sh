#!/usr/bin/env bash
# Engine speed, GL and CPU side by side: median per-stage times of warm runs (engine_bench).
# usage: bench/engine_table.sh [MESH] [RESOLUTIONS...]   (defaults: bun_zipper, 128 256 512 1024)
# Prints a markdown table; docs/benchmarks.md holds its latest output.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=${1:-../shared/data/meshes/bun_zipper.obj}
shift || true
resolutions=("${@:-128 256 512 1024}")
[ $# -eq 0 ] && resolutions=(128 256 512 1024)
repeat=${REPEAT:-5}
echo "| resolution | backend | dims | draws x/y/z | prep | draw | readback | vote | total (ms) | cold (ms) |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for r in "${resolutions[@]}"; do
  for b in gl cpu; do
    ./build/bench/engine_bench "$mesh" -r "$r" --backend "$b" --repeat "$repeat" --json |
      python3 -c '
import json, sys
j = json.load(sys.stdin)
m = j["median_ms"]
print("| %d | %s | %s | %s | %.1f | %.1f | %.1f | %.1f | **%.1f** | %.0f |" % (
    j["resolution"], j["backend"].split(" (")[0], "x".join(map(str, j["dims"])),
    "/".join(map(str, j["passes"])), m.get("prep", 0), m.get("draw", 0), m.get("readback", 0),
    m.get("vote", 0), m["total"], j["cold_ms"]))'
  done
done
