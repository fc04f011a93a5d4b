#!/usr/bin/env python3
"""The engine's memory estimate (gpu/job_memory.h) against a fresh process's real peak RSS.

engine_bench --streamed runs one job the way the server does (slabs to a sink, no volume) and
reports its peak RSS beside EstimateEngineBytes. A 64^3 run gives the process's own baseline
(code, heap, the mesh); the 1024^3 job's peak above it must stay within the estimate (+10%),
and the estimate must not be more than 2.5x that peak: a job that held a volume of the grid
(128 MiB at 1024^3 here) would break the first bound.

Then a triangle soup (100k separate small triangles, written here): every edge a boundary edge
and every triangle an open piece, so the preparation's join of open pieces is the job's peak.
Its peak above the same baseline, less the soup itself (the file read and the mesh parsed), must
stay within the estimate, and the estimate within 4x of it (before the join's memory was in
the estimate, a soup like it peaked at 11x the estimate).

Usage: streamed_peak_rss_test.py ENGINE_BENCH MESH
"""
import json
import os
import random
import subprocess
import sys
import tempfile


def run(bench, mesh, resolution):
    out = subprocess.run([bench, mesh, "-r", str(resolution), "--backend", "cpu", "--repeat", "1",
                          "--streamed", "--json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def check_soup(bench, base):
    triangles = 100000
    rng = random.Random(7)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "soup.obj")
        with open(path, "w") as f:
            for _ in range(triangles):
                x, y, z = rng.random(), rng.random(), rng.random()
                f.write("v %.6f %.6f %.6f\nv %.6f %.6f %.6f\nv %.6f %.6f %.6f\n" %
                        (x, y, z, x + 0.01 * rng.random(), y + 0.01 * rng.random(), z,
                         x, y + 0.01 * rng.random(), z + 0.01 * rng.random()))
            for i in range(triangles):
                f.write("f %d %d %d\n" % (3 * i + 1, 3 * i + 2, 3 * i + 3))
        soup_mib = (os.path.getsize(path) + triangles * 4 * 12) / 2**20  # file, positions, triangles
        job = run(bench, path, 64)
    above = job["peak_rss_mib"] - base - soup_mib
    estimate = job["estimate_mib"]
    print(f"soup of {triangles} triangles at 64^3: peak {job['peak_rss_mib']:.1f} MiB, "
          f"{above:.1f} above the baseline and the soup's own {soup_mib:.1f}; "
          f"estimate {estimate:.1f} MiB")
    ok = True
    if above > estimate * 1.1:
        print("FAIL: the soup job's peak exceeds its estimate")
        ok = False
    if estimate > 4 * max(above, 1.0):
        print("FAIL: the soup's estimate is more than 4x its peak")
        ok = False
    return ok


def main():
    bench, mesh = sys.argv[1], sys.argv[2]
    base = run(bench, mesh, 64)["peak_rss_mib"]
    job = run(bench, mesh, 1024)
    above = job["peak_rss_mib"] - base
    estimate = job["estimate_mib"]
    print(f"baseline {base:.1f} MiB; 1024^3 job: peak {job['peak_rss_mib']:.1f} MiB, "
          f"{above:.1f} above the baseline; estimate {estimate:.1f} MiB")
    ok = True
    if above > estimate * 1.1:
        print(f"FAIL: the job's peak ({above:.1f} MiB above the baseline) exceeds its estimate")
        ok = False
    if estimate > 2.5 * above:
        print(f"FAIL: the estimate is more than 2.5x the job's peak")
        ok = False
    ok = check_soup(bench, base) and ok
    print("passed" if ok else "failed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
