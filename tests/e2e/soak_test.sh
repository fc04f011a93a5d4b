#!/usr/bin/env bash
# Soak: a real voxelizer-server kept saturated by voxelize-load for SOAK_SECONDS (default 60;
# docs/reliability.md has the 5-minute run) with a quarter of the calls invalid on purpose
# (truncated and random uploads, bad options), while clients are SIGKILLed mid-call every few
# seconds. Passes when no call got a status other than its expected one (every OK reply's crc32
# and solid count verified by the client), every killed client's job was let go (queue and
# workers idle afterwards), and the idle server's RSS grew less than 10% and its open file
# descriptors not at all between the end of the warm-up and the end of the run.
# usage: soak_test.sh BUILD_DIR DATA_DIR      (SOAK_SECONDS, SOAK_REPORT=file for the figures)
# SOAK_CHECK_MEMORY=0 reports RSS without judging it: under ASan the allocator's quarantine (and
# its shadow memory) grows by design, so only the normal build's RSS says anything about leaks.
set -euo pipefail
build=$1
data=$2
seconds=${SOAK_SECONDS:-60}
warmup=$((seconds / 6 > 10 ? seconds / 6 : 10))
work=$(mktemp -d)
server=""
cleanup() {
  jobs -p | xargs -r kill -9 2> /dev/null || true
  [ -n "$server" ] && { kill -TERM "$server" 2> /dev/null || true; wait "$server" 2> /dev/null || true; }
  rm -rf "$work"
}
trap cleanup EXIT

"$build/server/voxelizer-server" --listen 127.0.0.1:0 --port-file "$work/port" --workers 2 \
  --queue-capacity 16 --metrics-listen 127.0.0.1:0 --log-level info 2> "$work/server.log" &
server=$!
for _ in $(seq 300); do [ -s "$work/port" ] && break; sleep 0.1; done
[ -s "$work/port" ] || { echo "FAIL: the server did not start"; cat "$work/server.log"; exit 1; }
target=127.0.0.1:$(cat "$work/port")
# The bound metrics port is only in the log (the production level, info: the soak pays for
# its per-job lines too).
metrics_port=$(grep -o 'metrics on http://[^ ]* (port [0-9]*)' "$work/server.log" | grep -o '[0-9]*)$' | tr -d ')')
[ -n "$metrics_port" ] || { echo "FAIL: no metrics port found"; exit 1; }

scrape() {  # prints /metrics
  exec 3<> "/dev/tcp/127.0.0.1/$metrics_port"
  printf 'GET /metrics HTTP/1.0\r\nHost: localhost\r\n\r\n' >&3
  cat <&3
  exec 3<&-
}
metric() { scrape | awk -v m="$1" '$1 == m {print $2}'; }
rss_kb() { awk '/^VmRSS:/ {print $2}' "/proc/$server/status"; }
fds() { ls "/proc/$server/fd" | wc -l; }
# Idle: nothing queued or running (a killed client's job must have been let go).
wait_idle() {
  for _ in $(seq 200); do
    [ "$(metric voxelizer_queue_depth)" = 0 ] && [ "$(metric voxelizer_jobs_running)" = 0 ] && return 0
    sleep 0.1
  done
  return 1
}

meshes=("$data/teapot.obj" "$data/bunny.drc" "$data/spider.obj" "$data/car.obj")
load() {  # DURATION OUT
  "$build/client/voxelize-load" --target "$target" -c 8 -z "$1" -r 32,64,96 --invalid-fraction 0.25 \
    --deadline 120s --format json "${meshes[@]}" > "$2"
}

# Clients killed mid-call (their big jobs are part of the steady state, so the warm-up has
# them too): each runs 192^3 jobs, so that it dies during its calls, and is SIGKILLed 1.5 s in.
start_killer() {  # COUNT_FILE
  (
    kills=0
    while :; do
      "$build/client/voxelize-load" --target "$target" -c 4 -z 600s -r 192 --format json \
        "$data/bunny.drc" > /dev/null 2>&1 &
      victim=$!
      sleep 1.5
      kill -9 "$victim" 2> /dev/null && kills=$((kills + 1))
      wait "$victim" 2> /dev/null || true
      echo "$kills" > "$1"
      sleep 3.5
    done
  ) &
  killer=$!
}
stop_killer() {
  kill "$killer" 2> /dev/null || true
  wait "$killer" 2> /dev/null || true
  # It may have been stopped between starting a client and killing it.
  pkill -9 -f -- "-z 600s -r 192" 2> /dev/null || true
}

echo "soak: warm-up ${warmup}s, then ${seconds}s against $target (metrics port $metrics_port)"
start_killer "$work/warmup-kills"
load "${warmup}s" "$work/warmup.json"
stop_killer
wait_idle || { echo "FAIL: not idle after the warm-up"; exit 1; }
sleep 1
rss_start=$(rss_kb)
fds_start=$(fds)

start_killer "$work/kills"
rss_peak=$rss_start
(
  while :; do rss_kb >> "$work/rss"; sleep 1; done
) &
sampler=$!

status=0
load "${seconds}s" "$work/soak.json" || status=$?
stop_killer
kill "$sampler" 2> /dev/null || true
wait "$sampler" 2> /dev/null || true
idle=1
wait_idle || idle=0
sleep 1
rss_end=$(rss_kb)
fds_end=$(fds)
[ -s "$work/rss" ] && rss_peak=$(sort -n "$work/rss" | tail -1)
kills=$(cat "$work/kills" 2> /dev/null || echo 0)

json() { grep -o "\"$1\":[0-9.]*" "$work/soak.json" | head -1 | cut -d: -f2; }
count=$(json count)
errors=$(json errors)
verified=$(json verified)
invalid_sent=$(grep -o '"sent":[0-9]*' "$work/soak.json" | cut -d: -f2)
invalid_refused=$(grep -o '"refused_as_expected":[0-9]*' "$work/soak.json" | cut -d: -f2)
cancelled=$(metric 'voxelizer_requests_total{code="CANCELLED",method="Voxelize"}')
growth=$(awk -v a="$rss_start" -v b="$rss_end" 'BEGIN {printf "%.1f", 100 * (b - a) / a}')
summary="soak: ${seconds}s, $count calls ($verified verified OK replies, $invalid_sent invalid sent, $invalid_refused refused as expected), $errors unexpected statuses; $kills clients SIGKILLed mid-call (server counted ${cancelled:-0} cancelled calls); RSS ${rss_start} -> ${rss_end} kB (${growth}%, peak ${rss_peak} kB); fds ${fds_start} -> ${fds_end}"
echo "$summary"
if [ -n "${SOAK_REPORT:-}" ]; then
  printf '%s\n' "$summary" > "$SOAK_REPORT"
  cat "$work/soak.json" >> "$SOAK_REPORT"
fi

fail=0
[ "$status" = 0 ] || { echo "FAIL: voxelize-load exited $status"; cat "$work/soak.json"; fail=1; }
[ "${errors:-1}" = 0 ] || { echo "FAIL: unexpected statuses"; cat "$work/soak.json"; fail=1; }
[ "${verified:-0}" -gt 0 ] || { echo "FAIL: no verified replies"; fail=1; }
[ "${invalid_sent:-0}" -gt 0 ] && [ "$invalid_sent" = "$invalid_refused" ] ||
  { echo "FAIL: invalid requests not all refused as expected"; fail=1; }
[ "$kills" -gt 0 ] || { echo "FAIL: no client was killed"; fail=1; }
[ "$idle" = 1 ] || { echo "FAIL: jobs still queued or running after the clients were killed"; fail=1; }
if [ "${SOAK_CHECK_MEMORY:-1}" != 0 ]; then
  awk -v g="$growth" 'BEGIN {exit !(g < 10)}' || { echo "FAIL: RSS grew ${growth}% (limit 10%)"; fail=1; }
fi
[ "$fds_end" -le "$fds_start" ] || { echo "FAIL: file descriptors grew $fds_start -> $fds_end"; ls -l "/proc/$server/fd"; fail=1; }
kill -0 "$server" 2> /dev/null || { echo "FAIL: the server died"; fail=1; }
[ "$fail" = 0 ] && echo "soak passed"
exit $fail
