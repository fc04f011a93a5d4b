#!/usr/bin/env bash
# End to end: voxelize through a real voxelizer-server and in-process gives the same binvox
# bytes, for an OBJ (encoded by the client) and a .drc (sent as it is), and a bad request
# fails with the server's message while the server keeps serving; --stats prints valid JSON.
# usage: cli_server_e2e_test.sh BUILD_DIR DATA_DIR
set -euo pipefail
build=$1
data=$2
work=$(mktemp -d)
"$build/server/voxelizer-server" --listen 127.0.0.1:0 --port-file "$work/port" --workers 2 \
  --backend cpu --log-level warn &
server=$!
trap 'kill -TERM $server 2>/dev/null || true; wait $server 2>/dev/null || true; rm -rf "$work"' EXIT
for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
target="127.0.0.1:$(cat "$work/port")"
fail=0
for input in "$data/teapot.obj" "$data/teapot.drc" "$data/spider.obj"; do
  "$build/client/voxelize" "$input" -o "$work/remote.binvox" -r 48 --server "$target"
  "$build/client/voxelize" "$input" -o "$work/local.binvox" -r 48 --local --backend cpu
  if cmp -s "$work/remote.binvox" "$work/local.binvox"; then
    echo "same voxels through the server and in-process: $(basename "$input")"
  else
    echo "FAIL: server and in-process differ for $input"; fail=1
  fi
done
if "$build/client/voxelize" "$data/teapot.obj" -o "$work/x.binvox" -r 5000 --server "$target" 2> "$work/err"; then
  echo "FAIL: resolution 5000 was accepted"; fail=1
elif ! grep -q "resolution" "$work/err"; then
  echo "FAIL: the error does not name the resolution: $(cat "$work/err")"; fail=1
fi
"$build/client/voxelize" "$data/teapot.obj" -o "$work/after.binvox" -r 16 --server "$target" ||
  { echo "FAIL: the server stopped serving after a bad request"; fail=1; }
# --stats: one JSON object per file, valid JSON even for a file name that is not UTF-8.
odd="$work/caf$(printf '\351').obj"
cp "$data/teapot.obj" "$odd"
"$build/client/voxelize" "$odd" -o "$work/odd.binvox" -r 16 --server "$target" --stats --quiet > "$work/stats"
if ! python3 -c '
import json, sys
r = json.loads(open(sys.argv[1], "rb").read().decode("utf-8"))
assert r["input"].endswith("caf\ufffd.obj"), r["input"]
assert r["dims"][0] == 16 or max(r["dims"]) == 16, r["dims"]
assert r["solid_voxels"] > 0 and r["ms"]["total"] > 0 and r["attempts"] == 1, r
# binvox alone streams: written as the slabs arrived, the first of them before the call ended.
assert "write" in r["ms"] and 0 < r["first_runs_ms"] <= r["ms"]["remote"], r
' "$work/stats"; then
  echo "FAIL: --stats did not print the expected JSON: $(cat "$work/stats")"; fail=1
fi
# The streamed binvox from the server is the file --local writes.
"$build/client/voxelize" "$odd" -o "$work/odd-local.binvox" -r 16 --local --quiet &&
  cmp "$work/odd.binvox" "$work/odd-local.binvox" ||
  { echo "FAIL: the server's streamed binvox differs from --local's"; fail=1; }
if [ $fail = 0 ]; then echo "6 passed, 0 failed"; else echo "e2e failed"; fi
exit $fail
