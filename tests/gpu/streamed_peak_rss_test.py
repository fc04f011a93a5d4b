#!/usr/bin/env python3
"""The engine's memory estimate (gpu/job_memory.h) against a fresh process's real peak RSS.

engine_bench --streamed runs one job the way the server does (slabs to a sink, no volume) and
reports its peak RSS beside EstimateEngineBytes. A 64^3 run gives the process's own baseline
(code, heap, the mesh); the 1024^3 job's peak above it must stay within the estimate (+10%),
and the estimate must not be more than 2.5x that peak: a job that held a volume of the grid
(128 MiB at 1024^3 here) would break the first bound.

Usage: streamed_peak_rss_test.py ENGINE_BENCH MESH
"""
import json
import subprocess
import sys


def run(bench, mesh, resolution):
    out = subprocess.run([bench, mesh, "-r", str(resolution), "--backend", "cpu", "--repeat", "1",
                          "--streamed", "--json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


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
    print("passed" if ok else "failed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
