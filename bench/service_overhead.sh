#!/usr/bin/env bash
# Service cost and scaling, on this machine:
#  1. overhead: the same job in-process (engine_bench, warm) and end to end through
#     voxelizer-server over loopback (voxelize-load, one call at a time, mesh pre-encoded), at
#     RES^3; overhead = 1 - in-process / end-to-end (medians);
#  2. throughput against workers: voxelize-load closed loop with 4 clients for DURATION against
#     a server with 1 and 2 workers: the CPU backend with 1 thread per worker and with all cores
#     per worker, and GL on llvmpipe with LP_NUM_THREADS=1 per context and with the default.
# usage: bench/service_overhead.sh [OUT_DIR]   (env: MESH, RES=256, TPUT_RES=128, DURATION=10s)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-bench/out/service}
mkdir -p "$out"
mesh=${MESH:-../shared/data/meshes/bun_zipper.obj}
res=${RES:-256}
tput_res=${TPUT_RES:-128}
duration=${DURATION:-10s}
server=
stop_server() { if [ -n "$server" ]; then kill -TERM "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; server=; fi; }
trap stop_server EXIT
# start_server [ENV=VALUE...] -- [SERVER FLAGS...]
start_server() {
  local envs=()
  while [ $# -gt 0 ] && [ "$1" != -- ]; do envs+=("$1"); shift; done
  shift
  rm -f "$out/port"
  env "${envs[@]}" ./build/server/voxelizer-server --listen 127.0.0.1:0 --port-file "$out/port" \
    --log-level warn --queue-capacity 64 "$@" &
  server=$!
  for _ in $(seq 200); do [ -s "$out/port" ] && break; sleep 0.1; done
  target="127.0.0.1:$(cat "$out/port")"
  ./build/client/voxelize-load --target "$target" -c 1 -n 2 -r 16 "$mesh" > /dev/null  # warm up
}
field() { python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print($2)" "$1"; }

echo "### Overhead at ${res}^3 ($(basename "$mesh"), CPU backend)" > "$out/service.md"
./build/bench/engine_bench "$mesh" -r "$res" --backend cpu --repeat 9 --json > "$out/inprocess.json"
start_server -- --backend cpu --workers 1
./build/client/voxelize-load --target "$target" -c 1 -n 15 -r "$res" --format json "$mesh" > "$out/remote.json"
stop_server
python3 - "$(field "$out/inprocess.json" 'r["median_ms"]["total"]')" \
  "$(field "$out/remote.json" 'r["latency_ms"]["p50"]')" >> "$out/service.md" <<'PY'
import sys
l, r = float(sys.argv[1]), float(sys.argv[2])
print("\n| in-process (median ms) | through the server (p50 ms) | overhead |\n|---|---|---|")
print("| %.1f | %.1f | %.0f%% |" % (l, r, 100 * (1 - l / r)))
PY

{
  echo
  echo "### Throughput against workers (${tput_res}^3, 4 clients, $duration closed loop)"
  echo
  echo "| backend | per worker | 1 worker (jobs/s) | 2 workers (jobs/s) | 2 / 1 |"
  echo "|---|---|---|---|---|"
} >> "$out/service.md"
while read -r label backend threads envvar; do
  rates=()
  for workers in 1 2; do
    start_server "$envvar" -- --workers "$workers" --backend "$backend" --cpu-threads "$threads"
    ./build/client/voxelize-load --target "$target" -c 4 --duration "$duration" -r "$tput_res" \
      --format json "$mesh" > "$out/tput-$label-$workers.json"
    stop_server
    rates+=("$(field "$out/tput-$label-$workers.json" 'r["rps"]')")
  done
  python3 -c "import sys; a,b=float(sys.argv[3]),float(sys.argv[4]); print('| %s | %s | %.2f | %.2f | **%.2fx** |' % (sys.argv[1], sys.argv[2], a, b, b/a))" \
    "$backend" "$label" "${rates[0]}" "${rates[1]}" >> "$out/service.md"
done <<'CASES'
1-cpu-thread cpu 1 VOXEL_UNUSED=1
all-cores cpu 0 VOXEL_UNUSED=1
LP_NUM_THREADS=1 gl 0 LP_NUM_THREADS=1
llvmpipe-default gl 0 VOXEL_UNUSED=1
CASES
cat "$out/service.md"
