#!/usr/bin/env python3
"""Seed inputs for the request and RLE fuzzers, encoded by hand (no protobuf module needed).

usage: make_seeds.py REQUEST_DIR RLE_DIR
"""
import os
import struct
import sys


def varint(n):
    out = b""
    while True:
        b = n & 0x7F
        n >>= 7
        out += bytes([b | (0x80 if n else 0)])
        if not n:
            return out


def field(number, wire, payload):
    key = varint((number << 3) | wire)
    if wire == 0:
        return key + varint(payload)
    if wire == 1:
        return key + struct.pack("<d", payload)
    return key + varint(len(payload)) + payload  # wire 2


def vec3(x, y, z):
    return field(1, 1, x) + field(2, 1, y) + field(3, 1, z)


def options(**o):
    out = b""
    if "resolution" in o:
        out += field(1, 0, o["resolution"])
    if "voxel_size" in o:
        out += field(2, 1, o["voxel_size"])
    if "bounds" in o:
        lo, hi = o["bounds"]
        out += field(3, 2, field(1, 2, vec3(*lo)) + field(2, 2, vec3(*hi)))
    for name, number in (("padding", 4), ("mode", 5), ("method", 6), ("disable_batching", 7),
                         ("vote", 9), ("grouping", 10), ("cubic", 11)):
        if name in o:
            out += field(number, 0, o[name])
    if "label" in o:
        out += field(8, 2, o["label"].encode())
    return field(1, 2, out)  # VoxelizeRequest.options


def main():
    request_dir, rle_dir = sys.argv[1], sys.argv[2]
    requests = [
        options(resolution=64),
        options(resolution=128, padding=2, mode=2, method=1, vote=1, grouping=1, cubic=1, label="seed"),
        options(voxel_size=0.01, bounds=((-1, -1, -1), (1, 1, 1))),
        options(resolution=16, disable_batching=1, method=4),
        options(resolution=4096),
        options(voxel_size=1e-9),
    ]
    for i, r in enumerate(requests):
        with open(os.path.join(request_dir, "seed%d" % i), "wb") as f:
            f.write(r)
    # RLE: 5 header bytes (dims and slab range, see rle_decoding_fuzzer.cc), then uint32 runs.
    def rle(header, runs):
        return bytes(header) + b"".join(struct.pack("<I", r) for r in runs)
    n = 4 * 10 * 3  # dims (1 + 3, 1 + 9, 1 + 2), all 4 slabs
    seeds = [rle([3, 9, 2, 0, 3], [n]), rle([3, 9, 2, 0, 3], [0, n]),
             rle([3, 9, 2, 0, 3], [1] * n), rle([3, 9, 2, 1, 1], [5, 10, 15, 30])]
    for i, s in enumerate(seeds):
        with open(os.path.join(rle_dir, "seed%d" % i), "wb") as f:
            f.write(s)


if __name__ == "__main__":
    main()
