#!/usr/bin/env bash
# One job split over local servers (`voxelize --split N --server A,B`) against the same job on
# one server: wall time of the whole `voxelize` process, the CLI's and each server's peak RSS,
# and whether the split file is byte-identical to the unsplit one. Servers: CPU backend, one
# worker each, on 127.0.0.1; each job runs twice and the second (warm) run is reported.
# usage: bench/split_servers.sh [MESH] [RES] > table.md   (bun_zipper.obj, 2048)
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=${1:-../shared/data/meshes/bun_zipper.obj}
res=${2:-2048}
out=$(mktemp -d)
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$out"' EXIT
for name in a b; do
  ./build/server/voxelizer-server --listen 127.0.0.1:0 --port-file "$out/port$name" --backend cpu \
    --workers 1 --log-level warn 2> "$out/server$name.log" &
  pids+=($!)
done
for name in a b; do
  for _ in $(seq 100); do [ -s "$out/port$name" ] && break; sleep 0.1; done
done
a=127.0.0.1:$(cat "$out/porta")
b=127.0.0.1:$(cat "$out/portb")
hwm() { awk '/VmHWM/ {printf "%.0f", $2 / 1024}' "/proc/$1/status"; }
run() {  # run NAME ARGS...: the second of two runs
  local name=$1; shift
  for _ in 1 2; do
    /usr/bin/time -f "%e %M" -o "$out/time" ./build/client/voxelize "$mesh" -r "$res" \
      -o "$out/$name.binvox" --deadline 900000 --quiet "$@"
  done
  read -r wall rss < "$out/time"
  echo "| $name | $wall | $((rss / 1024)) | $(hwm "${pids[0]}") | $(hwm "${pids[1]}") |"
}
echo "| run (${res}^3) | wall s | CLI peak RSS MiB | server A peak RSS MiB | server B peak RSS MiB |"
echo "|---|---|---|---|---|"
run one-server --server "$a"
run split-2 --server "$a,$b" --split 2
echo
if cmp -s "$out/one-server.binvox" "$out/split-2.binvox"; then
  echo "The split file is byte-identical to the one-server file."
else
  echo "The split file DIFFERS from the one-server file."
fi
