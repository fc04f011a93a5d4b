#!/usr/bin/env python3
"""Turns bench/table1.sh's results.jsonl into the markdown table and a bar plot.

usage: table1_report.py RESULTS.jsonl OUT.md OUT.png
"""
import collections
import json
import os
import sys

PAPER = ("The paper's Table 1 (128^3, 2012 hardware), traditional vs grouped: Al Capone 3440 "
         "faces, 21 parts: 1.6 s vs 14.3 s; teapot 6320 faces, 4 parts: 1.0 s vs 2.5 s; dinopet "
         "15945 faces, 23 parts: 1.9 s vs 18.6 s; castle 6493 faces, 21 parts: 2.0 s vs 19.2 s "
         "(grouped 2.5-10x traditional).")


def main():
    results, md, png = sys.argv[1], sys.argv[2], sys.argv[3]
    runs = collections.OrderedDict()
    for line in open(results):
        r = json.loads(line)
        name = os.path.splitext(os.path.basename(r["mesh"]))[0]
        backend = r["backend"].split(" (")[0].replace("gl: ", "gl ")
        runs.setdefault((name, backend), {})[r["variant"]] = r

    rows = ["| mesh | vertices | faces | parts | backend | grouping (ms) | traditional: solid, ms | "
            "paper grouped (unbatched): solid, passes, ms | ours (batched): solid, passes, ms | ours / traditional |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for (name, backend), v in runs.items():
        t, p, o = v["traditional"], v["paper"], v["ours"]
        ms = lambda r: r["median_ms"]["total"]
        passes = lambda r: sum(r["passes"])
        rows.append("| %s | %d | %d | %d | %s | %.2f | %d, %.1f | %d, %d, %.1f | %d, %d, %.1f | **%.2fx** |" % (
            name, o["vertices"], o["triangles"], o["components"], backend, o["median_ms"].get("prep", 0.0),
            t["solid_voxels"], ms(t), p["solid_voxels"], passes(p), ms(p), o["solid_voxels"], passes(o), ms(o),
            ms(o) / ms(t)))
    with open(md, "w") as f:
        f.write("\n".join(rows) + "\n\n" + PAPER + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    backends = sorted({b for _, b in runs})
    fig, axes = plt.subplots(1, len(backends), figsize=(6 * len(backends), 4), squeeze=False)
    for ax, backend in zip(axes[0], backends):
        names = [n for n, b in runs if b == backend]
        for k, (variant, label) in enumerate([("traditional", "traditional"), ("paper", "paper grouped"),
                                              ("ours", "ours (batched)")]):
            ax.bar([i + 0.27 * (k - 1) for i in range(len(names))],
                   [runs[(n, backend)][variant]["median_ms"]["total"] for n in names], 0.27, label=label)
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names, rotation=20)
        ax.set_ylabel("ms (median of warm runs)")
        ax.set_title("128^3, %s" % backend)
        ax.legend()
    fig.tight_layout()
    fig.savefig(png, dpi=90)


if __name__ == "__main__":
    main()
