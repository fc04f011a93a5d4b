#!/usr/bin/env bash
# End to end: `voxelize --split N --server A,B` over two real voxelizer-server processes writes
# the same file as one unsplit call and as --local: binvox at 1024^3 (cubic: the window holds
# the mesh) and nrrd on a grid whose slab count is odd; a range sent to a dead target is
# retried on a live one to the same bytes; a list of targets without --split is refused.
# usage: cli_split_e2e_test.sh BUILD_DIR DATA_DIR
set -euo pipefail
build=$1
data=$2
work=$(mktemp -d)
pids=()
trap 'for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done; rm -rf "$work"' EXIT
start_server() {
  "$build/server/voxelizer-server" --listen 127.0.0.1:0 --port-file "$work/port$1" --workers 1 \
    --backend cpu --log-level warn &
  pids+=($!)
}
start_server a
start_server b
for name in a b; do
  for _ in $(seq 100); do [ -s "$work/port$name" ] && break; sleep 0.1; done
done
a="127.0.0.1:$(cat "$work/porta")"
b="127.0.0.1:$(cat "$work/portb")"
vox="$build/client/voxelize"
fail=0
same() {  # same FILE1 FILE2 WHAT
  if cmp -s "$1" "$2"; then echo "same bytes: $3"; else echo "FAIL: $3 differ"; fail=1; fi
}
"$vox" "$data/bunny.obj" -o "$work/whole.binvox" -r 1024 --server "$a" --quiet
"$vox" "$data/bunny.obj" -o "$work/split.binvox" -r 1024 --server "$a,$b" --split 2 --quiet
same "$work/whole.binvox" "$work/split.binvox" "bunny 1024^3 binvox, unsplit and split in 2"
"$vox" "$data/spider.obj" -o "$work/local.nrrd" -r 119 --local --backend cpu --quiet
"$vox" "$data/spider.obj" -o "$work/split.nrrd" -r 119 --server "$a,$b" --split 2 --quiet
python3 -c 'import re,sys; h=open(sys.argv[1],"rb").read(400).decode("latin-1"); n=int(re.search(r"sizes: \d+ \d+ (\d+)", h).group(1)); print("nx =", n); sys.exit(n % 2 == 0)' "$work/split.nrrd" ||
  { echo "FAIL: the nrrd grid has an even slab count"; fail=1; }
same "$work/local.nrrd" "$work/split.nrrd" "spider nrrd (odd nx), --local and split in 2"
"$vox" "$data/spider.obj" -o "$work/split5.nrrd" -r 119 --server "$a,$b" --split 5 --quiet
same "$work/local.nrrd" "$work/split5.nrrd" "spider nrrd, --local and split in 5"
# A dead target first: its range fails UNAVAILABLE and is retried on the next target.
dead="127.0.0.1:$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')"
"$vox" "$data/spider.obj" -o "$work/retried.nrrd" -r 119 --server "$dead,$a" --split 2 --retries 2 \
  --stats --quiet > "$work/stats"
same "$work/local.nrrd" "$work/retried.nrrd" "spider nrrd, split with a range retried"
python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); assert r["attempts"] >= 2, r; print("attempts:", r["attempts"])' "$work/stats" ||
  { echo "FAIL: the retry was not counted"; fail=1; }
if "$vox" "$data/spider.obj" -o "$work/x.nrrd" -r 16 --server "$a,$b" 2> "$work/err"; then
  echo "FAIL: a list of targets without --split was accepted"; fail=1
fi
if [ $fail = 0 ]; then echo "all passed"; else echo "e2e failed"; fi
exit $fail
