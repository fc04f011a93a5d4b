#!/usr/bin/env bash
# A fresh server's first jobs: ROUNDS rounds, each starting every build's voxelizer-server anew
# (CPU backend, 1 worker, 127.0.0.1) and sending it MESH at RES twice with `voxelize --server`.
# Per job: ms to the first VoxelRuns (first_runs_ms), the call's ms, their ratio, and the
# server's draw (the crossings' collection, before the first slab). The JSON is parsed after
# each call, so that no interpreter starts beside the job.
# usage: bench/server_first_job.sh [MESH] [RES] [ROUNDS] [PREVIOUS_SERVER] > table.md
#   (../shared/data/meshes/bun_zipper.obj, 1024, 4; PREVIOUS_SERVER: another build's binary,
#   run alternating with this one's). SERVER_FLAGS adds flags to both, e.g. --warmup-resolution 0.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=${1:-../shared/data/meshes/bun_zipper.obj}
res=${2:-1024}
rounds=${3:-4}
builds=(./build/server/voxelizer-server)
[ -n "${4:-}" ] && builds=("$4" ./build/server/voxelizer-server)
out=$(mktemp -d)
server_pid=
trap '[ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null; rm -rf "$out"' EXIT
echo "| round | server | job | first VoxelRuns ms | call ms | first / call | server draw ms |"
echo "|---|---|---|---|---|---|---|"
for round in $(seq "$rounds"); do
  for server in "${builds[@]}"; do
    rm -f "$out/port"
    # shellcheck disable=SC2086
    "$server" --listen 127.0.0.1:0 --port-file "$out/port" --backend cpu --workers 1 \
      --log-level warn ${SERVER_FLAGS:-} 2> "$out/server.log" &
    server_pid=$!
    for _ in $(seq 200); do [ -s "$out/port" ] && break; sleep 0.05; done
    for job in 1 2; do
      ./build/client/voxelize "$mesh" -r "$res" -o "$out/x.binvox" --server "127.0.0.1:$(cat "$out/port")" \
        --stats --quiet > "$out/stats.json"
      python3 -c '
import json, sys
r = json.load(open(sys.argv[1])); ms = r["ms"]
print("| %s | %s | %s | %.0f | %.0f | %.0f%% | %.0f |" % (sys.argv[2], sys.argv[3], sys.argv[4],
      r["first_runs_ms"], ms["remote"], 100 * r["first_runs_ms"] / ms["remote"], ms["server.draw"]))' \
        "$out/stats.json" "$round" "$server" "$job"
    done
    kill "$server_pid"
    wait "$server_pid" 2>/dev/null || true
    server_pid=
  done
done
