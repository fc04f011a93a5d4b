#!/usr/bin/env python3
"""Compares binvox grids voxel for voxel: prints JSON with counts, IoU and differing voxels.

usage: binvox_compare.py TRUTH.binvox GRID.binvox [GRID.binvox ...]
"""
import json
import sys


def read_binvox(path):
    with open(path, "rb") as f:
        data = f.read()
    header_end = data.index(b"data\n") + 5
    header = data[:header_end].decode().split("\n")
    dims = None
    for line in header:
        if line.startswith("dim"):
            dims = tuple(int(v) for v in line.split()[1:4])
    total = dims[0] * dims[1] * dims[2]
    out = bytearray(total)
    pos = 0
    body = data[header_end:]
    for i in range(0, len(body) - 1, 2):
        value, count = body[i], body[i + 1]
        if value:
            out[pos:pos + count] = b"\x01" * count
        pos += count
    if pos != total:
        raise SystemExit(f"{path}: runs cover {pos} voxels, expected {total}")
    return dims, out


def main():
    truth_dims, truth = read_binvox(sys.argv[1])
    truth_count = truth.count(1)
    for path in sys.argv[2:]:
        dims, grid = read_binvox(path)
        if dims != truth_dims:
            raise SystemExit(f"{path}: dims {dims} differ from the truth's {truth_dims}")
        tp = sum(1 for a, b in zip(truth, grid) if a and b)
        filled = grid.count(1)
        fp = filled - tp
        fn = truth_count - tp
        union = tp + fp + fn
        print(json.dumps({"grid": path, "truth_voxels": truth_count, "filled": filled,
                          "fp": fp, "fn": fn, "differing": fp + fn,
                          "iou": (tp / union) if union else 1.0}))


if __name__ == "__main__":
    main()
