#!/usr/bin/env bash
# The server raises its soft open-file limit to the hard one at start: started with a soft
# limit of 128 (hard 4096), it holds 600 idle client connections and still answers health
# checks and a job, and answers again once they close. (Without the raise, accept4 fails with
# EMFILE at ~128 and gRPC's listener does not come back: grpc/grpc#20418.)
# usage: fd_limit_e2e_test.sh BUILD_DIR DATA_DIR
set -euo pipefail
build=$1
data=$2
work=$(mktemp -d)
prlimit --nofile=128:4096 "$build/server/voxelizer-server" --listen 127.0.0.1:0 \
  --port-file "$work/port" --workers 1 --backend cpu --log-level info 2> "$work/log" &
server=$!
trap 'kill -TERM $server 2>/dev/null || true; wait $server 2>/dev/null || true; rm -rf "$work"' EXIT
for _ in $(seq 100); do [ -s "$work/port" ] && break; sleep 0.1; done
port=$(cat "$work/port")
fail=0
grep -q "open file limit 4096 (soft limit was 128)" "$work/log" ||
  { echo "FAIL: no raised limit in the log: $(head -5 "$work/log")"; fail=1; }
python3 - "$port" "$build/client/voxelize" "$data/teapot.obj" "$work" <<'PY' || fail=1
import socket, subprocess, sys, time
port, voxelize, mesh, work = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
target = "127.0.0.1:%d" % port
def healthy():
    return subprocess.run([voxelize, "--health", target, "--deadline", "5s"],
                          capture_output=True).returncode == 0
socks = []
for _ in range(600):
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    socks.append(s)
time.sleep(1.0)  # the server accepts them all
assert healthy(), "no health answer while 600 connections are open"
job = subprocess.run([voxelize, mesh, "-r", "24", "-o", work + "/held.binvox", "--server", target,
                      "--deadline", "20s", "--quiet"], capture_output=True, text=True)
assert job.returncode == 0, "no job served with 600 connections open: " + job.stderr
for s in socks:
    s.close()
time.sleep(0.5)
assert healthy(), "no health answer after the connections closed"
print("600 idle connections over a soft limit of 128: served throughout")
PY
if [ $fail = 0 ]; then echo "all passed"; else echo "e2e failed"; fi
exit $fail
