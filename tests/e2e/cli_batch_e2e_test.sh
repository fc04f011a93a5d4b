#!/usr/bin/env bash
# End to end for the CLI's batch mode against a real voxelizer-server:
#  1. every output format is the same file through the server and in-process;
#  2. a batch over a folder holding good meshes, a corrupt one and an unsupported file, started
#     while the server is down and the server started 2 s later: the good ones succeed (the
#     client retries UNAVAILABLE), the exit code is non-zero, the report names both bad files;
#  3. the same batch again with --skip-existing redoes nothing.
# usage: cli_batch_e2e_test.sh BUILD_DIR DATA_DIR
set -euo pipefail
build=$1
data=$2
voxelize=$build/client/voxelize
work=$(mktemp -d)
server=
stop_server() { if [ -n "$server" ]; then kill -TERM "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; server=; fi; }
trap 'stop_server; rm -rf "$work"' EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }

# A port nobody listens on yet, so the batch can start before the server.
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
target="127.0.0.1:$port"
start_server() {
  "$build/server/voxelizer-server" --listen "$target" --workers 2 --backend cpu --log-level warn &
  server=$!
}

# 1. Same files through the server and in-process, every format.
start_server
for _ in $(seq 100); do "$voxelize" "$data/teapot.obj" -o "$work/probe.raw" -r 4 --server "$target" --retries 0 --quiet 2>/dev/null && break; sleep 0.1; done
formats=binvox,vox,nrrd,raw,png
"$voxelize" "$data/teapot.obj" "$data/spider.obj" --out-dir "$work/remote" --format "$formats" -r 40 --server "$target" --quiet
"$voxelize" "$data/teapot.obj" "$data/spider.obj" --out-dir "$work/local" --format "$formats" -r 40 --local --backend cpu --quiet
for name in teapot spider; do
  for ext in binvox vox nrrd raw raw.json png; do
    check "$name.$ext through the server == in-process" "cmp -s '$work/remote/$name.$ext' '$work/local/$name.$ext'"
  done
done
check "--health says SERVING" "[ \"\$('$voxelize' --health '$target')\" = SERVING ]"

# The progress line: drawn on a terminal (a pty from script(1)), never into a file or with --quiet.
cr=$(printf '\r')
if command -v script > /dev/null; then
  script -qec "'$voxelize' '$data/spider.obj' -o '$work/tty.binvox' -r 24 --server '$target'" /dev/null > "$work/tty.out"
  check "a terminal gets the progress line" "grep -q '$cr\[#*\.*\] [01]/1' '$work/tty.out'"
  script -qec "'$voxelize' '$data/spider.obj' -o '$work/tty.binvox' -r 24 --server '$target' --quiet" /dev/null > "$work/quiet.out"
  check "--quiet draws nothing on a terminal" "[ ! -s '$work/quiet.out' ]"
fi
"$voxelize" "$data/spider.obj" -o "$work/file.binvox" -r 24 --server "$target" 2> "$work/file.err"
check "stderr to a file: a summary line, no progress line" "grep -q 'spider.obj -> ' '$work/file.err' && ! grep -q '$cr' '$work/file.err'"
stop_server

check "--health fails when nobody listens" "! '$voxelize' --health '$target' --deadline 1s 2> /dev/null"

# 2. A folder with good, corrupt and unsupported files; the server comes up 2 s after the batch.
mkdir -p "$work/in/sub"
cp "$data/teapot.obj" "$work/in/"
cp "$data/teapot.drc" "$work/in/sub/teapot_drc.drc"
cp "$data/spider.obj" "$work/in/sub/"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n' > "$work/in/broken.obj"
echo "not a mesh" > "$work/in/readme.txt"
set +e
"$voxelize" "$work/in" --out-dir "$work/out" --format binvox,png -r 32 --server "$target" -j 2 \
  > "$work/batch.out" 2> "$work/batch.err" &
batch=$!
sleep 2
start_server
wait $batch
code=$?
set -e
cat "$work/batch.err"
check "batch exit code is 1 when a file failed (got $code)" "[ $code = 1 ]"
check "the report names the corrupt file" "grep -q 'broken.obj: INVALID_ARGUMENT' '$work/batch.err'"
check "the report names the unsupported file" "grep -q \"readme.txt: INVALID_ARGUMENT: unsupported mesh format '.txt'\" '$work/batch.err'"
check "the report counts 3 succeeded, 2 failed" "grep -q '5 files: 3 succeeded, 2 failed' '$work/batch.err'"
for out in teapot.binvox teapot.png sub/teapot_drc.binvox sub/spider.binvox sub/spider.png; do
  check "wrote $out" "[ -s '$work/out/$out' ]"
done
check "the batch's teapot == a single in-process run" \
  "'$voxelize' '$data/teapot.obj' -o '$work/teapot_local.binvox' -r 32 --local --backend cpu --quiet && cmp -s '$work/out/teapot.binvox' '$work/teapot_local.binvox'"

# 3. Again with --skip-existing: nothing is redone (the outputs keep their times).
before=$(stat -c '%i %Y' "$work"/out/teapot.binvox "$work"/out/sub/*.binvox | md5sum)
set +e
"$voxelize" "$work/in" --out-dir "$work/out" --format binvox,png -r 32 --server "$target" --skip-existing \
  > /dev/null 2> "$work/again.err"
set -e
after=$(stat -c '%i %Y' "$work"/out/teapot.binvox "$work"/out/sub/*.binvox | md5sum)
check "--skip-existing skips the 3 done files" "grep -q '3 skipped (outputs exist)' '$work/again.err'"
check "--skip-existing rewrote nothing" "[ '$before' = '$after' ]"
check "--skip-existing still reports the 2 bad files" "grep -q '0 succeeded, 3 skipped (outputs exist), 2 failed' '$work/again.err'"

if [ $fail = 0 ]; then echo "cli batch e2e: all passed"; else echo "cli batch e2e: FAILED"; fi
exit $fail
