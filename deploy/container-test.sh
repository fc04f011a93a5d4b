#!/usr/bin/env bash
# Builds the image and proves it works: starts the server container on a loopback port, runs the
# image's own client on the bundled mesh and a short voxelize-load against it, checks the
# results (and the image's HEALTHCHECK), then stops and removes the container. Exits non-zero
# on any failure. Uses docker or podman, whichever exists (podman first). With no registry
# reachable, the Debian base images are made once with debootstrap from the apt mirror.
# usage: deploy/container-test.sh   (env: IMAGE=voxelizer:test, KEEP_IMAGE=1 keeps it, default 1)
set -euo pipefail
cd "$(dirname "$0")/.."
image=${IMAGE:-voxelizer:test}
if command -v podman > /dev/null; then
  engine=podman
  # This machine's podman needs these (no registry, no cgroup limits for the default ulimits).
  common=(--runtime runc --network=host --ulimit nofile=1024:1024 --ulimit nproc=4096:4096)
  # Docker's image format: OCI images have no HEALTHCHECK.
  build=(podman build --pull=never --format docker "${common[@]}")
  run=(podman run "${common[@]}")
elif command -v docker > /dev/null; then
  engine=docker
  build=(docker build --network=host)
  run=(docker run --network=host)
else
  echo "container-test: neither podman nor docker is installed" >&2
  exit 1
fi
work=$(mktemp -d)
name=voxelizer-test-$$
cleanup() {
  "$engine" rm -f "$name" > /dev/null 2>&1 || true
  rm -rf "$work"
  [ "${KEEP_IMAGE:-1}" = 1 ] || "$engine" rmi -f "$image" > /dev/null 2>&1 || true
}
trap cleanup EXIT

# Base images: FROM debian:bookworm and debian:bookworm-slim, made locally when missing.
mirror() {
  local uri
  uri=$(grep -h -m1 -E '^(URIs:|deb )' /etc/apt/sources.list.d/* /etc/apt/sources.list 2>/dev/null |
        grep -o -m1 'https\?://[^ ]*' || true)
  echo "${uri:-http://deb.debian.org/debian}"
}
for tag in bookworm bookworm-slim; do
  if ! "$engine" image inspect "docker.io/library/debian:$tag" > /dev/null 2>&1; then
    if [ ! -d "$work/rootfs" ]; then
      echo "container-test: making the debian:bookworm base image with debootstrap ($(mirror))"
      debootstrap --variant=minbase bookworm "$work/rootfs" "$(mirror)" > "$work/debootstrap.log" 2>&1 ||
        { tail -20 "$work/debootstrap.log"; exit 1; }
    fi
    tar -C "$work/rootfs" -c . | "$engine" import - "docker.io/library/debian:$tag" > /dev/null 2>&1
  fi
done
rm -rf "$work/rootfs"

echo "container-test: building $image with $engine"
start=$(date +%s)
"${build[@]}" -t "$image" . > "$work/build.log" 2>&1 || { tail -40 "$work/build.log"; exit 1; }
echo "container-test: built in $(( $(date +%s) - start )) s"

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
port=$(free_port)
metrics_port=$(free_port)
target=127.0.0.1:$port
"${run[@]}" -d --name "$name" -e VOXELIZER_LISTEN="$target" -e VOXELIZER_WORKERS=2 \
  -e VOXELIZER_METRICS_LISTEN="127.0.0.1:$metrics_port" \
  -e VOXELIZER_BACKEND=cpu "$image" > /dev/null 2> "$work/run.err"  # podman: no systemd timers here
client() { "${run[@]}" --rm --no-healthcheck -v "$work:/out" --entrypoint "$1" "$image" "${@:2}"; }
chmod 777 "$work"
for _ in $(seq 60); do
  client voxelize --health "$target" --deadline 1s > /dev/null 2>&1 && break
  sleep 0.5
done
fail=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fail=1; fi; }
check "the server container reports SERVING" "[ \"\$(client voxelize --health '$target')\" = SERVING ]"
client voxelize /usr/local/share/voxelizer/spot.obj -o /out/spot.binvox -o /out/spot.png -r 96 \
  --server "$target" 2>&1 | tail -2
check "the image's client wrote spot.binvox through the server" "head -2 '$work/spot.binvox' | grep -q 'dim 96 96 96'"
check "and spot.png" "[ -s '$work/spot.png' ]"
client voxelize /usr/local/share/voxelizer/spot.obj -o /out/spot.vdb -o /out/spot.npz -r 48 \
  --server "$target" --quiet
check "the image's client writes .vdb and .npz (their runtime libraries are in)" \
  "[ -s '$work/spot.vdb' ] && [ -s '$work/spot.npz' ]"
if [ -x build/client/voxelize ]; then
  build/client/voxelize data/spot.obj -o "$work/local.binvox" -r 96 --local --backend cpu --quiet
  check "the container's voxels equal this checkout's in-process run" "cmp -s '$work/spot.binvox' '$work/local.binvox'"
fi
client voxelize-load --target "$target" -c 4 --duration 5s -r 48 --format json \
  /usr/local/share/voxelizer/spot.obj > "$work/load.json"
cat "$work/load.json"
check "voxelize-load in the image: calls made, zero errors" \
  "python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); sys.exit(0 if r[\"count\"] > 0 and r[\"errors\"] == 0 else 1)' '$work/load.json'"
python3 -c 'import sys, urllib.request; sys.stdout.write(urllib.request.urlopen(sys.argv[1], timeout=5).read().decode())' \
  "http://127.0.0.1:$metrics_port/metrics" > "$work/metrics.txt" || true
check "the server's /metrics counts the calls" "grep -q 'voxelizer_requests_total{code=\"OK\",method=\"Voxelize\"}' '$work/metrics.txt'"
if [ "$engine" = podman ]; then
  check "the image's HEALTHCHECK passes" "podman healthcheck run '$name' > /dev/null 2>&1"
fi
check "the server still runs" "[ \"\$($engine inspect -f '{{.State.Running}}' '$name')\" = true ]"
"$engine" stop -t 10 "$name" > /dev/null 2>&1
check "SIGTERM ends the server with exit code 0" "[ \"\$($engine inspect -f '{{.State.ExitCode}}' '$name')\" = 0 ]"
if [ $fail = 0 ]; then echo "container-test: all passed"; else echo "container-test: FAILED"; fi
exit $fail
