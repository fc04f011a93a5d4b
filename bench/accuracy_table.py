#!/usr/bin/env python3
"""Turns bench/accuracy.sh results into docs/accuracy.md (tables and the issue's bars).

usage: accuracy_table.py RESULTS.jsonl MESH_README.md RESOLUTION
"""
import json
import re
import sys

VARIANTS = ["winding", "grouped", "traditional", "paper-grouped", "paper-traditional"]


def categories(readme_path):
    cats = {}
    with open(readme_path) as f:
        for line in f:
            m = re.match(r"\|\s*([\w\-]+)\.obj\s*\|.*\|\s*([\w\-]+)\s*\|\s*$", line)
            if m:
                cats[m.group(1)] = m.group(2)
    return cats


def main():
    results = [json.loads(line) for line in open(sys.argv[1])]
    cats = categories(sys.argv[2])
    res = sys.argv[3]
    by = {}
    for r in results:
        by.setdefault(r["mesh"], {})[r["variant"]] = r
    order = ["watertight", "non-manifold", "open", "interpenetrating", "mixed"]
    meshes = sorted(by, key=lambda m: (order.index(cats.get(m, "mixed")) if cats.get(m) in order else 9, m))
    backend = results[0]["backend"] if results else "?"

    out = []
    out.append("# Accuracy against winding-number truth\n")
    out.append(f"Every mesh of the shared test set at {res}^3 (cubic grid fitted by `voxelize`, no padding), "
               f"backend `{backend}`. Truth: `voxeval-truth` (generalized winding number >= 0.5 at each "
               "voxel center) on exactly the same grid; every voxel compared (no sampling).\n")
    out.append("Command: `bash bench/accuracy.sh` (needs `../shared/tools/voxeval`; writes this file).\n")
    out.append("Variants: **winding** = adaptive grouping + the winding vote (`--vote winding`: leak-aware, and "
               "where a column leaks the mesh's generalized winding number decides); **grouped** = adaptive "
               "grouping + leak-aware vote (the default); **traditional** = "
               "whole mesh as one group + leak-aware vote; **paper-grouped** = connected components + plain "
               "2-of-3 vote (the paper's method); **paper-traditional** = whole mesh + plain vote (the paper's "
               "comparison column).\n")
    out.append("| mesh | category | groups (open) | " + " | ".join(f"IoU {v}" for v in VARIANTS) +
               " | differing voxels (winding / grouped / traditional) | winding voxels (evaluations) |")
    out.append("|---|---|---|" + "---|" * len(VARIANTS) + "---|---|")
    for m in meshes:
        row = by[m]
        g = row.get("grouped", {})
        w = row.get("winding", {})
        cells = [f"{row[v]['iou']:.5f}" if v in row else "-" for v in VARIANTS]
        differing = " / ".join(str(row.get(v, {}).get("differing", "?"))
                               for v in ("winding", "grouped", "traditional"))
        out.append(f"| {m} | {cats.get(m, '?')} | {g.get('groups', '?')} ({g.get('open_groups', '?')}) | " +
                   " | ".join(cells) + f" | {differing} | "
                   f"{w.get('winding_voxels', '?')} ({w.get('winding_evaluations', '?')}) |")

    def mean(variant, pred):
        vals = [by[m][variant]["iou"] for m in meshes if pred(cats.get(m)) and variant in by[m]]
        return sum(vals) / len(vals) if vals else float("nan")

    not_watertight = lambda c: c != "watertight"
    out.append("")
    out.append("Mean IoU over the non-watertight meshes: " +
               ", ".join(f"{v} {mean(v, not_watertight):.4f}" for v in VARIANTS) + ".\n")

    checks = []
    wt = [m for m in meshes if cats.get(m) == "watertight"]
    checks.append(("watertight meshes exact (grouped: 0 differing voxels)",
                   all(by[m]["grouped"]["differing"] == 0 for m in wt),
                   ", ".join(f"{m} {by[m]['grouped']['differing']}" for m in wt)))
    worse = [m for m in meshes if by[m]["grouped"]["iou"] < by[m]["traditional"]["iou"] - 0.001]
    checks.append(("grouped at least as accurate as traditional (IoU within 0.001) on every mesh",
                   not worse, "worse on: " + (", ".join(worse) if worse else "none")))
    inter = [m for m in meshes if cats.get(m) in ("interpenetrating", "mixed")]
    not_better = [m for m in inter if not by[m]["grouped"]["iou"] > by[m]["traditional"]["iou"]]
    checks.append(("grouped strictly better than traditional on the interpenetrating and mixed meshes",
                   not not_better, "not better on: " + (", ".join(not_better) if not_better else "none")))
    mg = mean("grouped", not_watertight)
    checks.append(("mean IoU over the non-watertight meshes >= 0.97 (grouped)", mg >= 0.97, f"{mg:.4f}"))
    with_winding = [m for m in meshes if "winding" in by[m]]
    if with_winding:
        wt_winding = [m for m in wt if m in with_winding]
        checks.append(("watertight meshes exact (winding: 0 differing voxels)",
                       all(by[m]["winding"]["differing"] == 0 for m in wt_winding),
                       ", ".join(f"{m} {by[m]['winding']['differing']}" for m in wt_winding)))
        worse = [m for m in with_winding if "grouped" in by[m] and
                 by[m]["winding"]["iou"] < by[m]["grouped"]["iou"]]
        checks.append(("winding at least as accurate as grouped on every mesh (issue 17)",
                       not worse, "worse on: " + (", ".join(worse) if worse else "none")))
        mw = mean("winding", not_watertight)
        checks.append(("mean IoU over the non-watertight meshes >= 0.99 (winding, issue 17)", mw >= 0.99,
                       f"{mw:.4f}"))
        low = [m for m in with_winding if not_watertight(cats.get(m)) and by[m]["winding"]["iou"] < 0.97]
        checks.append(("no non-watertight mesh below IoU 0.97 (winding, issue 17)", not low,
                       "below: " + (", ".join(low) if low else "none")))
    out.append("## The bars of the engine issue\n")
    out.append("| bar | holds | figures |")
    out.append("|---|---|---|")
    for text, ok, detail in checks:
        out.append(f"| {text} | {'yes' if ok else '**no**'} | {detail} |")
    out.append("")
    print("\n".join(out))


if __name__ == "__main__":
    main()
