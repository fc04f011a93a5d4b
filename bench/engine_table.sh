#!/usr/bin/env bash
# Engine speed against resolution, GL and CPU side by side: median per-stage times of warm runs
# (engine_bench), as a markdown table on stdout and a plot.
# usage: bench/engine_table.sh [MESH] [RESOLUTIONS...]
#        (defaults: ../shared/data/meshes/bun_zipper.obj, 64 128 256 512 1024; 2048 of
#        bun_zipper is 6.4 G voxels, over the engine's default max_voxels of 2^31)
# Writes bench/out/resolution/results.jsonl and resolution.png; docs/benchmarks.md quotes it.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=${1:-../shared/data/meshes/bun_zipper.obj}
shift || true
resolutions=("$@")
[ $# -eq 0 ] && resolutions=(64 128 256 512 1024)
repeat=${REPEAT:-5}
out=bench/out/resolution
mkdir -p "$out"
: > "$out/results.jsonl"
echo "| resolution | backend | dims | draws x/y/z | prep | draw | readback | vote | total (ms) | cold (ms) |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for r in "${resolutions[@]}"; do
  for b in gl cpu; do
    ./build/bench/engine_bench "$mesh" -r "$r" --backend "$b" --repeat "$repeat" --json | tee -a "$out/results.jsonl" |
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
"${PYTHON:-/usr/bin/python3}" - "$out/results.jsonl" "$out/resolution.png" <<'PY'
import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
runs = [json.loads(l) for l in open(sys.argv[1])]
fig, ax = plt.subplots(figsize=(7, 4))
for backend in sorted({r["backend"] for r in runs}):
    rs = sorted((r for r in runs if r["backend"] == backend), key=lambda r: r["resolution"])
    xs = [r["resolution"] for r in rs]
    for stage, style in (("total", "-"), ("draw", "--"), ("vote", ":")):
        ax.plot(xs, [r["median_ms"].get(stage, 0) for r in rs], style, marker="o",
                label="%s %s" % (backend.split(" (")[0], stage))
ax.set_xscale("log", base=2)
ax.set_yscale("log")
ax.set_xlabel("resolution (voxels along the longest side)")
ax.set_ylabel("ms (median of warm runs)")
ax.set_title("bun_zipper, grouped, per stage")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=90)
PY
