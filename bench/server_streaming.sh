#!/usr/bin/env bash
# Large grids through voxelizer-server into a streamed .binvox with `voxelize --server`: time to
# the first VoxelRuns, the call's time, the server's and the CLI's peak RSS, and whether the
# 2048^3 file is byte-identical to `voxelize --local`'s. One server (CPU backend, 1 worker) on
# 127.0.0.1; it is asked for 1024^3 three times (the first job is cold), then 2048^3, 4096^3.
# usage: bench/server_streaming.sh [MESH] > table.md   (MESH: ../shared/data/meshes/bun_zipper.obj)
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=${1:-../shared/data/meshes/bun_zipper.obj}
out=$(mktemp -d)
server_pid=
trap '[ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null; rm -rf "$out"' EXIT
./build/server/voxelizer-server --listen 127.0.0.1:0 --port-file "$out/port" --backend cpu \
  --workers 1 --log-level warn 2> "$out/server.log" &
server_pid=$!
for _ in $(seq 100); do [ -s "$out/port" ] && break; sleep 0.1; done
target=127.0.0.1:$(cat "$out/port")
echo "| grid | first VoxelRuns ms | call ms | server ms | server peak RSS MiB | CLI peak RSS MiB |"
echo "|---|---|---|---|---|---|"
for res in 1024 1024 1024 2048 4096; do
  /usr/bin/time -f %M -o "$out/cli_rss" ./build/client/voxelize "$mesh" -r "$res" \
    -o "$out/s$res.binvox" --server "$target" --deadline 900000 --stats --quiet > "$out/stats"
  server_rss=$(awk '/VmHWM/ {print $2}' "/proc/$server_pid/status")
  python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
print("| %d^3 | %.0f | %.0f | %.0f | %.0f | %.0f |" % (int(sys.argv[2]), r["first_runs_ms"],
      r["ms"]["remote"], r["ms"]["server.total"], int(sys.argv[3]) / 1024,
      int(open(sys.argv[4]).read()) / 1024))' "$out/stats" "$res" "$server_rss" "$out/cli_rss"
done
./build/client/voxelize "$mesh" -r 2048 -o "$out/l2048.binvox" --local --quiet
echo
if cmp -s "$out/s2048.binvox" "$out/l2048.binvox"; then
  echo "2048^3: the server's streamed file is byte-identical to --local's."
else
  echo "2048^3: the server's file DIFFERS from --local's."
fi
