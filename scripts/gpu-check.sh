#!/usr/bin/env bash
# The GPU check: one run (under 10 minutes on a GPU host) that proves the GL backend on an
# NVIDIA GPU and measures it against the CPU backend. Steps:
#   1. install the build's packages (scripts/install-deps.sh --build-only) and build Release
#      (skipped with --no-build);
#   2. list the EGL devices (engine_bench --list-devices) and stop, exit 1, unless one is an
#      NVIDIA device with a working context (--software: Mesa's llvmpipe instead);
#   3. the GL tests (gl_tests, and the server's *GlTest) on that device: VOXEL_TEST_EGL_DEVICE
#      is "hardware" (or "software"), so a test cannot pass on llvmpipe by falling back;
#   4. engine_bench, GL against CPU, on bun_zipper and 2CylinderEngine at 256..2048 (what is left
#      after 7 minutes is skipped, and says so);
#   5. a local voxelizer-server with --backend gl --egl-device all (software: software) voxelizes
#      each mesh, compared voxel for voxel with voxelize --local on the GL backend (must be
#      identical) and on the CPU backend (near-ties may differ: at most one voxel in 1000);
#   6. OUT/gpu-check.json and OUT/gpu-check.md (all steps), the raw outputs under OUT/raw/.
# Exit 0 when every step passed; 1 when one failed (the report says which); 2 on bad usage.
#
# usage: scripts/gpu-check.sh [--software] [--quick] [--no-build] [--build DIR] [--out DIR]
#                             [--meshes DIR] [--resolutions N,N,...]
#   --software     run on Mesa's llvmpipe (any machine; CI runs it with --quick)
#   --quick        resolutions 64,128, one mesh, a few GL tests (about 10 s on 2 cores)
#   --no-build     use the binaries already in the build folder
#   --build DIR    the build folder (default build/)
#   --out DIR      where the results go (default BUILD/gpu-check)
#   --meshes DIR   bun_zipper.obj and 2CylinderEngine.obj (default ../shared/data/meshes beside
#                  the checkout); without them tests/data's bunny.obj and teapot.obj
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build
out=""
meshes_dir=$root/../shared/data/meshes
software=0 quick=0 do_build=1 resolutions=""
usage() { sed -n '/^# usage:/,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//' >&2; exit 2; }
while [ $# -gt 0 ]; do
  case $1 in
    --software) software=1 ;;
    --quick) quick=1 ;;
    --no-build) do_build=0 ;;
    --build) build=$(realpath -m "${2:?--build needs a folder}"); shift ;;
    --out) out=$(realpath -m "${2:?--out needs a folder}"); shift ;;
    --meshes) meshes_dir=${2:?--meshes needs a folder}; shift ;;
    --resolutions) resolutions=${2:?--resolutions needs N,N,...}; shift ;;
    -h|--help) usage ;;
    *) echo "gpu-check: unknown argument '$1'" >&2; usage ;;
  esac
  shift
done
out=${out:-$build/gpu-check}
raw=$out/raw
mkdir -p "$raw"
rm -f "$out/gpu-check.json" "$out/gpu-check.md" "$raw"/*
log() { echo "gpu-check: $*" >&2; }
started=$(date -u +%Y-%m-%dT%H:%M:%SZ)
SECONDS=0

if [ $software = 1 ]; then mode=software; device=software; else mode=hardware; device=hardware; fi
if [ $quick = 1 ]; then
  resolutions=${resolutions:-64,128}
  server_resolution=64
  gl_filter='EglDisplayGlTest.*:ContextPoolGlTest.EglDevice*:GlVsCpuTest.SphereMatchesCpu'
  server_filter='EglDevicesGlTest.*'
else
  resolutions=${resolutions:-256,512,1024,2048}
  server_resolution=256
  gl_filter='*'
  server_filter='*GlTest.*'
fi
meshes=()
for m in bun_zipper 2CylinderEngine; do
  [ -f "$meshes_dir/$m.obj" ] && meshes+=("$(realpath "$meshes_dir/$m.obj")")
done
if [ ${#meshes[@]} -eq 0 ]; then
  log "no meshes in $meshes_dir: taking tests/data's bunny and teapot"
  meshes=("$root/tests/data/bunny.obj" "$root/tests/data/teapot.obj")
fi
[ $quick = 1 ] && meshes=("${meshes[0]}")

bench=$build/bench/engine_bench
server=$build/server/voxelizer-server
voxelize=$build/client/voxelize

# The EGL devices as JSON, and whether the run may go on: an NVIDIA device that made a context
# (hardware), or Mesa's software device (--software). 1: no such device; 2: no list at all.
check_devices() {
  if ! "$bench" --list-devices --json > "$raw/devices.json" 2> "$raw/devices.err"; then
    log "cannot list the EGL devices: $(cat "$raw/devices.err")"
    return 2
  fi
  "$bench" --list-devices > "$raw/devices.txt" 2>&1 || true
  /usr/bin/python3 - "$raw/devices.json" $mode <<'EOF'
import json, sys
devices = json.load(open(sys.argv[1]))["devices"]
want = sys.argv[2]
ok = [d for d in devices if d["renderer"] and (d["software"] if want == "software" else d["nvidia"])]
sys.exit(0 if ok else 1)
EOF
}
no_device() {
  if [ $software = 1 ]; then
    log "no working software EGL device (Mesa's llvmpipe): $(cat "$raw/devices.txt" "$raw/devices.err" 2>/dev/null)"
  else
    log "no NVIDIA EGL device: EGL lists $(tr '\n' ';' 2> /dev/null < "$raw/devices.txt" || echo nothing)"
    log "run this on a host with an NVIDIA GPU and its driver (libEGL_nvidia), or pass --software"
    log "to run the same checks on Mesa's llvmpipe"
  fi
  exit 1
}

# 1. Early: the EGL device check when engine_bench exists (a build may still replace one too old
# to list devices), else a look for the NVIDIA driver.
rc=0
if [ -x "$bench" ]; then
  check_devices || rc=$?
  if [ $rc = 1 ] || { [ $rc = 2 ] && [ $do_build = 0 ]; }; then no_device; fi
elif [ $software = 0 ] && ! ls /usr/share/glvnd/egl_vendor.d/*nvidia* > /dev/null 2>&1 &&
     ! command -v nvidia-smi > /dev/null; then
  log "no NVIDIA driver (no GLVND EGL vendor file for NVIDIA, no nvidia-smi)"
  no_device
fi
if [ $do_build = 1 ]; then
  log "installing the build's packages and building (Release) into $build"
  bash "$root/scripts/install-deps.sh" --build-only
  BUILD_DIR=$build BUILD_TYPE=Release \
    TARGETS="engine_bench voxelizer-server voxelize gl_tests server_tests" bash "$root/scripts/build.sh"
fi
for b in "$bench" "$server" "$voxelize" "$build/tests/gl_tests" "$build/tests/server_tests"; do
  [ -x "$b" ] || { log "missing $b: build it, or run without --no-build"; exit 1; }
done
rc=0
check_devices || rc=$?
[ $rc = 0 ] || no_device
log "EGL devices:"; sed 's/^/  /' "$raw/devices.txt" >&2

# 2. The GL tests on the device (gtest's JSON per binary).
export VOXEL_TEST_EGL_DEVICE=$device
log "GL tests on the $device device"
timeout 300 "$build/tests/gl_tests" --gtest_filter="$gl_filter" \
  --gtest_output="json:$raw/gl_tests.json" > "$raw/gl_tests.log" 2>&1 || true
timeout 300 "$build/tests/server_tests" --gtest_filter="$server_filter" \
  --gtest_output="json:$raw/server_gl_tests.json" > "$raw/server_gl_tests.log" 2>&1 || true

# 3. engine_bench, GL against CPU. Big grids run once warm (plus the cold run).
IFS=, read -r -a res_list <<< "$resolutions"
for mesh in "${meshes[@]}"; do
  for r in "${res_list[@]}"; do
    repeat=3; [ "$r" -ge 1024 ] && repeat=1
    name=$(basename "$mesh" .obj)
    if [ $SECONDS -gt 420 ]; then  # keep the run under 10 minutes: the server check comes next
      for b in gl cpu; do echo "skipped: the run's time budget was spent" > "$raw/bench-$name-$r-$b.err"; done
      log "engine_bench $name at $r: skipped (time budget)"
      continue
    fi
    log "engine_bench $name at $r"
    timeout 300 "$bench" "$mesh" -r "$r" --backend gl --egl-device $device --repeat $repeat --json \
      > "$raw/bench-$name-$r-gl.json" 2> "$raw/bench-$name-$r-gl.err" || true
    timeout 300 "$bench" "$mesh" -r "$r" --backend cpu --repeat $repeat --json \
      > "$raw/bench-$name-$r-cpu.json" 2> "$raw/bench-$name-$r-cpu.err" || true
  done
done

# 4. Through a local server on the GL backend, against the CPU backend in-process.
server_device=all; [ $software = 1 ] && server_device=software
"$server" --listen 127.0.0.1:0 --port-file "$raw/port" --workers 2 --backend gl \
  --egl-device $server_device --log-level info > "$raw/server.log" 2>&1 &
server_pid=$!
trap 'kill -TERM $server_pid 2>/dev/null || true; wait $server_pid 2>/dev/null || true' EXIT
for _ in $(seq 300); do [ -s "$raw/port" ] || ! kill -0 $server_pid 2>/dev/null && break; sleep 0.1; done
if [ -s "$raw/port" ]; then
  target=127.0.0.1:$(cat "$raw/port")
  for mesh in "${meshes[@]}"; do
    name=$(basename "$mesh" .obj)
    log "voxelize $name at $server_resolution: server (gl), --local --backend cpu and gl"
    timeout 300 "$voxelize" "$mesh" -r $server_resolution -o "$raw/server-$name-gl.raw" \
      --server "$target" --quiet --stats > "$raw/server-$name-gl.stats" 2> "$raw/server-$name-gl.err" || true
    timeout 300 "$voxelize" "$mesh" -r $server_resolution -o "$raw/server-$name-cpu.raw" \
      --local --backend cpu --quiet --stats > "$raw/server-$name-cpu.stats" 2> "$raw/server-$name-cpu.err" || true
    timeout 300 "$voxelize" "$mesh" -r $server_resolution -o "$raw/server-$name-local-gl.raw" \
      --local --backend gl --egl-device $device --quiet > /dev/null 2> "$raw/server-$name-local-gl.err" || true
  done
else
  log "the server did not start: $(tail -3 "$raw/server.log")"
fi
kill -TERM $server_pid 2>/dev/null || true
wait $server_pid 2>/dev/null || true
trap - EXIT

# 5. The report.
/usr/bin/python3 - "$out" "$mode" "$quick" "$started" "$SECONDS" "$resolutions" "$server_resolution" \
  "${meshes[@]}" <<'EOF'
import json, os, platform, re, sys
out, mode, quick, started, seconds, resolutions, server_res = sys.argv[1:8]
meshes = sys.argv[8:]
raw = os.path.join(out, "raw")
def load(name):
    try:
        with open(os.path.join(raw, name)) as f:
            return json.loads(f.read() or "null")
    except (OSError, ValueError):
        return None
def error_of(name):
    try:
        return open(os.path.join(raw, name)).read().strip()[-500:]
    except OSError:
        return ""

report = {"mode": mode, "quick": quick == "1", "started": started, "host": platform.node(),
          "devices": (load("devices.json") or {}).get("devices", [])}
failures = []

tests = {"tests": 0, "failed": 0, "skipped": 0, "failed_names": [], "skipped_names": []}
for name in ("gl_tests.json", "server_gl_tests.json"):
    run = load(name)
    if run is None:
        failures.append("GL tests: no result from " + name)
        continue
    for suite in run.get("testsuites", []):
        for t in suite.get("testsuite", []):
            full = suite["name"] + "." + t["name"]
            tests["tests"] += 1
            if t.get("failures"):
                tests["failed"] += 1
                tests["failed_names"].append(full)
            elif t.get("result") == "SKIPPED":
                tests["skipped"] += 1
                tests["skipped_names"].append(full)
if tests["tests"] == 0:
    failures.append("GL tests: none ran")
if tests["failed"]:
    failures.append("GL tests failed: " + ", ".join(tests["failed_names"]))
if tests["skipped"]:  # a skipped GL test did not run on the device
    failures.append("GL tests skipped: " + ", ".join(tests["skipped_names"]))
report["gl_tests"] = tests

bench = []
for mesh in meshes:
    name = os.path.splitext(os.path.basename(mesh))[0]
    for r in resolutions.split(","):
        row = {"mesh": name, "resolution": int(r)}
        for backend in ("gl", "cpu"):
            result = load("bench-%s-%s-%s.json" % (name, r, backend))
            if result is None:
                row[backend] = {"error": error_of("bench-%s-%s-%s.err" % (name, r, backend))}
                if row[backend]["error"].startswith("skipped"):
                    continue
                failures.append("engine_bench %s %s %s: %s" % (name, r, backend, row[backend]["error"][-200:]))
                continue
            row[backend] = {k: result[k] for k in ("backend", "dims", "passes", "solid_voxels", "repeat",
                                                   "cold_ms", "peak_rss_mib")}
            row[backend]["median_total_ms"] = result["median_ms"].get("total")
        if "solid_voxels" in row["gl"] and "solid_voxels" in row["cpu"]:
            row["solid_voxels_differ"] = row["gl"]["solid_voxels"] - row["cpu"]["solid_voxels"]
            if row["gl"]["median_total_ms"]:
                row["cpu_over_gl"] = round(row["cpu"]["median_total_ms"] / row["gl"]["median_total_ms"], 2)
        bench.append(row)
report["bench"] = bench

try:
    server_log = open(os.path.join(raw, "server.log")).read()
except OSError:
    server_log = ""
workers = re.search(r"\d+ workers: .*", server_log)  # the server's line naming each worker's device
server = {"resolution": int(server_res), "workers": workers.group(0) if workers else "", "meshes": []}
for mesh in meshes:
    name = os.path.splitext(os.path.basename(mesh))[0]
    row = {"mesh": name}
    paths = [os.path.join(raw, "server-%s-%s.raw" % (name, b)) for b in ("gl", "cpu", "local-gl")]
    if all(os.path.exists(p) for p in paths):
        a, b, local = (open(p, "rb").read() for p in paths)
        row["voxels"] = len(a)
        row["identical"] = a == b
        row["differing_voxels"] = (sum(x != y for x, y in zip(a, b)) + abs(len(a) - len(b))) if a != b else 0
        row["solid_gl"], row["solid_cpu"] = a.count(1), b.count(1)
        row["same_as_local_gl"] = a == local
        for p in paths:  # 256^3 is 16 MiB each
            os.remove(p)
        # The server adds nothing to the engine: its GL volume is the in-process GL one.
        if a != local:
            failures.append("server %s: the server's GL volume differs from voxelize --local --backend gl" % name)
        # GL and CPU follow the same rules except at near-ties (a crossing within rounding of a
        # voxel center; CAD meshes have whole faces of them): up to one voxel in 1000 may differ.
        if row["differing_voxels"] > max(8, len(a) // 1000):
            failures.append("server %s: %d voxels differ from the CPU backend" % (name, row["differing_voxels"]))
    else:
        row["error"] = error_of("server-%s-gl.err" % name) or error_of("server-%s-cpu.err" % name) or server_log[-300:]
        failures.append("server %s: %s" % (name, row["error"][-200:]))
    for b in ("gl", "cpu"):
        try:
            row[b + "_ms"] = json.loads(open(os.path.join(raw, "server-%s-%s.stats" % (name, b))).read())["ms"]["total"]
        except (OSError, ValueError, KeyError):
            pass
    server["meshes"].append(row)
report["server"] = server
report["seconds"] = int(seconds)
report["failures"] = failures
report["ok"] = not failures
json.dump(report, open(os.path.join(out, "gpu-check.json"), "w"), indent=1)

renderer = ", ".join("%d: %s%s" % (d["index"], d["renderer"] or d["error"], " (NVIDIA)" if d["nvidia"] else "")
                     for d in report["devices"])
md = ["# GPU check (%s%s), %s on %s" % (mode, ", quick" if report["quick"] else "", started, report["host"]), "",
      "EGL devices: " + renderer, "",
      "GL tests (VOXEL_TEST_EGL_DEVICE=%s): %d run, %d failed, %d skipped" % (
          "software" if mode == "software" else "hardware", tests["tests"], tests["failed"], tests["skipped"]), "",
      "## engine_bench, GL against CPU (median of the warm runs, ms)", "",
      "| mesh | resolution | dims | GL ms | CPU ms | CPU/GL | GL cold ms | solid voxels GL - CPU |",
      "|---|---|---|---|---|---|---|---|"]
for row in bench:
    gl, cpu = row["gl"], row["cpu"]
    md.append("| %s | %d | %s | %s | %s | %s | %s | %s |" % (
        row["mesh"], row["resolution"], "x".join(map(str, gl.get("dims") or cpu.get("dims") or [])),
        gl.get("median_total_ms", gl.get("error", "")[:40]), cpu.get("median_total_ms", cpu.get("error", "")[:40]),
        row.get("cpu_over_gl", ""),
        gl.get("cold_ms", ""), row.get("solid_voxels_differ", "")))
md += ["", "GL backend: " + next((r["gl"]["backend"] for r in bench if "backend" in r["gl"]), "none"), "",
       "## voxelizer-server --backend gl against voxelize --local --backend cpu, at %d" % server["resolution"], "",
       server["workers"], "",
       "| mesh | voxels | same as CPU | voxels differing from CPU | same as local GL | solid (GL) | server ms | local CPU ms |",
       "|---|---|---|---|---|---|---|---|"]
for row in server["meshes"]:
    md.append("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
        row["mesh"], row.get("voxels", ""), row.get("identical", row.get("error", "")[:80]),
        row.get("differing_voxels", ""), row.get("same_as_local_gl", ""), row.get("solid_gl", ""),
        row.get("gl_ms", ""), row.get("cpu_ms", "")))
md += ["", "%s in %d s." % ("All checks passed" if report["ok"] else "FAILED: " + "; ".join(failures), report["seconds"]), ""]
open(os.path.join(out, "gpu-check.md"), "w").write("\n".join(md))
print("\n".join(md))
sys.exit(0 if report["ok"] else 1)
EOF
