#!/usr/bin/env bash
# End to end: SIGINT or SIGTERM in the middle of `voxelize --local` leaves no temporary behind:
#  1. a batch of 16 meshes into .raw (42 MB each at -r 384), -j 2, signalled once a file is
#     written while another's .raw temporary exists: exit 130 (SIGINT) or 143 (SIGTERM), the
#     summary line, no *.tmp-* file, and every .raw left is complete;
#  2. one streamed binvox (-o x.binvox, written slab by slab while the engine votes), signalled
#     once its temporary holds slabs: the same, and no binvox file;
#  3. a SIGINT the shell told voxelize to ignore (a script's plain `cmd &`) is ignored.
# Runs 1 and 2 start as `( exec voxelize ... ) &`, which keeps SIGINT at its default. A run that
# ends before the signal could be sent (a slow poll on a loaded machine) is tried again.
# usage: cli_interrupt_e2e_test.sh BUILD_DIR DATA_DIR
set -euo pipefail
build=$1
data=$2
voxelize=$build/client/voxelize
work=$(mktemp -d)
run=
trap 'if [ -n "$run" ]; then kill -KILL "$run" 2>/dev/null || true; fi; rm -rf "$work"' EXIT
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }

# Polls (every 10 ms, up to 60 s) until the command $1 succeeds; false if the run ends first.
await() {
  for _ in $(seq 6000); do
    eval "$1" && return 0
    kill -0 "$run" 2> /dev/null || return 1
    sleep 0.01
  done
  return 1
}
temporaries() { find "$1" -name '*.tmp-*' | wc -l; }
# Runs voxelize ARGS... in the background with stderr to $work/err; sets $run.
start() {
  ( exec "$voxelize" "$@" 2> "$work/err" ) &
  run=$!
}
# Waits for the run; sets $code.
finish() {
  set +e
  wait "$run"
  code=$?
  set -e
  run=
}
# interrupt SIGNAL CONDITION OUT ARGS...: runs voxelize ARGS... into the fresh folder OUT and
# sends SIGNAL once CONDITION holds, up to three times until the signal lands; sets $code.
interrupt() {
  local signal=$1 condition=$2 out=$3
  shift 3
  for attempt in 1 2 3; do
    rm -rf "$out"
    mkdir -p "$out"
    start "$@"
    if await "$condition"; then kill -"$signal" "$run"; fi
    finish
    [ "$code" = 0 ] || return 0
    echo "attempt $attempt ended before SIG$signal; again"
  done
}
summary_of() {  # the expected summary line, as a grep pattern
  echo "^voxelize: interrupted by SIG$1 after [0-9]* of $2 files\? ([0-9]* written); partial outputs removed\$"
}

mkdir "$work/in"
for i in $(seq -w 16); do cp "$data/bunny.obj" "$work/in/bunny$i.obj"; done

# 1. The batch, once with each signal.
for signal in INT TERM; do
  out=$work/out_$signal
  interrupt "$signal" "compgen -G '$out/*.raw' > /dev/null && compgen -G '$out/*.raw.tmp-*' > /dev/null" \
    "$out" "$work/in" --out-dir "$out" --format raw -r 384 --local --backend cpu -j 2
  cat "$work/err"
  expected=$([ "$signal" = INT ] && echo 130 || echo 143)
  check "batch: SIG$signal exits $expected (got $code)" "[ $code = $expected ]"
  check "batch: SIG$signal prints the summary" "grep -q '$(summary_of "$signal" 16)' '$work/err'"
  check "batch: SIG$signal leaves no temporary" "[ \$(temporaries '$out') = 0 ]"
  written=$(find "$out" -name '*.raw' | sort)
  # Not `echo | head -n 1`: under pipefail an early exit of head can fail the script silently.
  first=${written%%$'\n'*}
  check "batch: SIG$signal keeps the finished files" "[ -n '$first' ]"
  for f in $written; do check "batch: $(basename "$f") is complete" "cmp -s '$f' '$first'"; done
done

# 2. A streamed binvox: its temporary grows slab by slab for the whole voxelization.
out=$work/stream
interrupt INT "[ -n \"\$(find '$out' -name '*.tmp-*' -size +0)\" ]" \
  "$out" "$data/bunny.obj" -o "$out/bunny.binvox" -r 1536 --local --backend cpu
cat "$work/err"
check "stream: SIGINT exits 130 (got $code)" "[ $code = 130 ]"
check "stream: SIGINT prints the summary" "grep -q '$(summary_of INT 1)' '$work/err'"
check "stream: SIGINT leaves no temporary and no binvox" "[ -z \"\$(ls -A '$out')\" ]"

# 3. Ignored at start, SIGINT stays ignored: the file is written.
out=$work/ignored
mkdir "$out"
"$voxelize" "$data/bunny.obj" -o "$out/bunny.raw" -r 384 --local --backend cpu --quiet &
run=$!
if await "compgen -G '$out/*.tmp-*' > /dev/null"; then kill -INT "$run"; fi
finish
check "ignored SIGINT: exits 0 (got $code)" "[ $code = 0 ]"
check "ignored SIGINT: the file is written" "[ -s '$out/bunny.raw' ] && [ \$(temporaries '$out') = 0 ]"

exit $fail
