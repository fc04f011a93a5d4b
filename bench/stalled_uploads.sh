#!/usr/bin/env bash
# The service-hardening issue's full-size case: 12 clients each upload 200 MiB and then go quiet,
# against one voxelizer-server with --memory-budget-bytes 1G (and --upload-idle-ms 10000): the
# server's peak RSS, what each client was told and when, and a normal call made meanwhile.
# usage: bench/stalled_uploads.sh > table.md   (about 20 s; PYTHONPATH: build/python, built)
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(mktemp -d)
./build/server/voxelizer-server --listen 127.0.0.1:0 --port-file "$out/port" --backend cpu \
  --workers 1 --memory-budget-bytes 1G --max-upload-bytes 256M --upload-idle-ms 10000 \
  --log-level warn 2> "$out/log" &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$out"' EXIT
for _ in $(seq 100); do [ -s "$out/port" ] && break; sleep 0.1; done
PYTHONPATH=build/python /usr/bin/python3 - "$(cat "$out/port")" "$pid" <<'PY'
import subprocess, sys, threading, time
import grpc
from voxelizer_client._proto import pb, pb_grpc

port, pid = int(sys.argv[1]), int(sys.argv[2])
target = "127.0.0.1:%d" % port
chunk = b"\0" * (1 << 20)
release = threading.Event()
results = [None] * 12
start = time.monotonic()

def hwm_mib():
    for line in open("/proc/%d/status" % pid):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024

def client(i):
    sent = [0.0]
    def requests():
        yield pb.VoxelizeRequest(options=pb.VoxelizeOptions(resolution=32))
        for _ in range(200):
            yield pb.VoxelizeRequest(mesh_chunk=chunk)
        sent[0] = time.monotonic()
        release.wait(120)  # open and silent
    channel = grpc.insecure_channel(target, options=[("grpc.use_local_subchannel_pool", 1)])
    stub = pb_grpc.VoxelizerStub(channel)
    try:
        for _ in stub.Voxelize(requests(), timeout=120):
            pass
        results[i] = ("OK", "", time.monotonic())
    except grpc.RpcError as e:
        results[i] = (e.code().name, e.details(), time.monotonic(), sent[0])

threads = [threading.Thread(target=client, args=(i,)) for i in range(12)]
for t in threads:
    t.start()
time.sleep(4)
normal = subprocess.run(["./build/client/voxelize", "tests/data/teapot.obj", "-r", "32", "-o", "/tmp/normal.binvox",
                         "--server", target, "--deadline", "20s", "--quiet"], capture_output=True, text=True)
normal_at = time.monotonic() - start
for t in threads:
    t.join()
release.set()
print("| client outcome | clients | ended after start s |")
print("|---|---|---|")
by = {}
for r in results:
    by.setdefault(r[0], []).append(r[2] - start)
for code, ends in sorted(by.items()):
    print("| %s | %d | %.1f to %.1f |" % (code, len(ends), min(ends), max(ends)))
print()
print("normal call at %.1f s: %s" % (normal_at, "served" if normal.returncode == 0 else "FAILED " + normal.stderr.strip()))
print("server peak RSS: %.0f MiB (budget 1024 MiB, 256 MiB of it set aside for the worker)" % hwm_mib())
for r in results:
    if r[0] == "CANCELLED":
        print("a stalled upload: '%s', %.1f s after its last byte" % (r[1], r[2] - r[3]))
        break
for r in results:
    if r[0] == "RESOURCE_EXHAUSTED":
        print("a refused upload: '%s'" % r[1])
        break
PY
