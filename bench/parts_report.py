#!/usr/bin/env python3
"""bench/parts_scaling.sh's results.jsonl -> a markdown table and a log-log plot.

usage: parts_report.py RESULTS.jsonl OUT.md OUT.png
"""
import collections
import json
import sys


def main():
    results, md, png = sys.argv[1:4]
    runs = collections.defaultdict(dict)  # (kind, backend, batching) -> parts -> run
    for line in open(results):
        r = json.loads(line)
        backend = r["backend"].split(" (")[0].replace("gl: ", "gl ")
        runs[(r["kind"], backend, r["batching"])][r["parts"]] = r
    parts = sorted({k for series in runs.values() for k in series})
    rows = ["| parts | layout | backend | batched: passes, ms | unbatched: passes, ms | unbatched / batched |",
            "|---|---|---|---|---|---|"]
    for kind in ("disjoint", "chain"):
        for backend in sorted({b for _, b, _ in runs}):
            for k in parts:
                b = runs[(kind, backend, "batched")].get(k)
                u = runs[(kind, backend, "unbatched")].get(k)
                if not b or not u:
                    continue
                tb, tu = b["median_ms"]["total"], u["median_ms"]["total"]
                rows.append("| %d | %s | %s | %d, %.1f | %d, %.1f | %.2fx |" % (
                    k, kind, backend, sum(b["passes"]), tb, sum(u["passes"]), tu, tu / tb))
    with open(md, "w") as f:
        f.write("\n".join(rows) + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    for ax, kind in zip(axes, ("disjoint", "chain")):
        for (k2, backend, batching), series in sorted(runs.items()):
            if k2 != kind:
                continue
            xs = sorted(series)
            ax.plot(xs, [series[x]["median_ms"]["total"] for x in xs], marker="o",
                    linestyle="-" if batching == "batched" else "--", label="%s %s" % (backend, batching))
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("parts")
        ax.set_ylabel("ms at 128^3 (median)")
        ax.set_title("%s parts" % kind)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=90)


if __name__ == "__main__":
    main()
