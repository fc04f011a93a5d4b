#!/usr/bin/env bash
# voxelize-load against a real voxelizer-server:
#  1. the smoke test: 8 concurrent clients for 10 s, zero errors, every reply verified (the
#     client library checks each volume's solid count and crc32 against the summary), and the
#     JSON report has every documented key;
#  2. a server whose queue is too small: the refusals appear in the status-code distribution
#     and the error messages, and the exit code is non-zero (--max-error-rate 0).
# usage: load_e2e_test.sh BUILD_DIR DATA_DIR [SMOKE_DURATION]
set -euo pipefail
build=$1
data=$2
duration=${3:-10s}
load=$build/client/voxelize-load
work=$(mktemp -d)
server=
stop_server() { if [ -n "$server" ]; then kill -TERM "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; server=; fi; }
trap 'stop_server; rm -rf "$work"' EXIT
start_server() {
  rm -f "$work/port"
  "$build/server/voxelizer-server" --listen 127.0.0.1:0 --port-file "$work/port" --backend cpu \
    --log-level warn "$@" &
  server=$!
  for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
  target="127.0.0.1:$(cat "$work/port")"
}
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
json() { python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

# 1. Smoke: 8 clients, a mix of meshes and resolutions.
start_server --workers 2 --queue-capacity 16
"$load" --target "$target" -c 8 --duration "$duration" -r 32,48 --format json \
  "$data/teapot.obj" "$data/teapot.drc" "$data/spider.obj" > "$work/smoke.json"
cat "$work/smoke.json"
check "smoke: some calls were made" "[ $(json "$work/smoke.json" "r['count']") -gt 8 ]"
check "smoke: zero errors" "[ $(json "$work/smoke.json" "r['errors']") = 0 ]"
check "smoke: every call OK" "[ $(json "$work/smoke.json" "r['status_codes'].get('OK', 0) == r['count']") = True ]"
check "smoke: the JSON has every key" \
  "[ $(json "$work/smoke.json" "all(k in r for k in ['count','errors','rps','latency_ms','status_codes','histogram','error_messages','voxels_per_s','upload_mb_per_s']) and all(k in r['latency_ms'] for k in ['p50','p90','p99','max'])") = True ]"
check "smoke: the histogram counts every call" "[ $(json "$work/smoke.json" "sum(b['count'] for b in r['histogram']) == r['count']") = True ]"
"$load" --target "$target" -c 2 -n 4 -r 24 "$data/teapot.obj" > "$work/smoke.txt"
check "text report: latency and status codes" "grep -q 'Latency (ms): min' '$work/smoke.txt' && grep -q '  OK: 4' '$work/smoke.txt'"
"$load" --target "$target" -c 2 -n 4 -r 24 --format csv "$data/teapot.obj" > "$work/smoke.csv"
check "csv report: a header and one row" "[ $(wc -l < "$work/smoke.csv") = 2 ] && head -1 '$work/smoke.csv' | grep -q '^count,errors,'"
stop_server

# 2. One worker and no queue: 8 clients get refusals, which the report and exit code show.
start_server --workers 1 --queue-capacity 0
set +e
"$load" --target "$target" -c 8 -n 40 -r 96 --format json "$data/spider.obj" > "$work/full.json" 2> "$work/full.err"
code=$?
set -e
cat "$work/full.json" "$work/full.err"
check "queue full: exit code 1 (got $code)" "[ $code = 1 ]"
check "queue full: RESOURCE_EXHAUSTED in the distribution" "[ $(json "$work/full.json" "r['status_codes'].get('RESOURCE_EXHAUSTED', 0) > 0") = True ]"
check "queue full: the message is reported" "[ $(json "$work/full.json" "any('queue full' in m for m in r['error_messages'])") = True ]"
check "queue full: errors add up" "[ $(json "$work/full.json" "r['errors'] == r['count'] - r['status_codes'].get('OK', 0)") = True ]"
set +e
"$load" --target "$target" -c 8 -n 40 -r 96 --format json --max-error-rate 1 "$data/spider.obj" > /dev/null 2>&1
code=$?
set -e
check "queue full with --max-error-rate 1: exit code 0 (got $code)" "[ $code = 0 ]"

if [ $fail = 0 ]; then echo "load e2e: all passed"; else echo "load e2e: FAILED"; fi
exit $fail
