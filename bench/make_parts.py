#!/usr/bin/env python3
"""Procedural meshes with k parts, for the part-count benchmarks, written as OBJ.

  make_parts.py disjoint K OUT.obj   K closed spheres on a grid, none touching
  make_parts.py chain K OUT.obj      K closed tori in chains of 8, each link interpenetrating
                                     the next

Every part is a closed, separate connected component, so grouped voxelization sees K groups.
"""
import math
import sys


def sphere(cx, cy, cz, r, rings=8, segments=12):
    verts, faces = [], []
    for i in range(1, rings):
        t = math.pi * i / rings
        for j in range(segments):
            p = 2 * math.pi * j / segments
            verts.append((cx + r * math.sin(t) * math.cos(p), cy + r * math.cos(t), cz + r * math.sin(t) * math.sin(p)))
    top, bottom = len(verts), len(verts) + 1
    verts += [(cx, cy + r, cz), (cx, cy - r, cz)]
    ring = lambda i, j: i * segments + j % segments
    for j in range(segments):
        faces.append((top, ring(0, j + 1), ring(0, j)))
        faces.append((bottom, ring(rings - 2, j), ring(rings - 2, j + 1)))
    for i in range(rings - 2):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            faces += [(a, b, d), (a, d, c)]
    return verts, faces


def torus(cx, cy, cz, major, minor, axis, majors=16, minors=8):
    verts, faces = [], []
    for i in range(majors):
        u = 2 * math.pi * i / majors
        for j in range(minors):
            v = 2 * math.pi * j / minors
            a = (major + minor * math.cos(v)) * math.cos(u)
            b = (major + minor * math.cos(v)) * math.sin(u)
            c = minor * math.sin(v)
            # Alternate the ring's plane so that neighbours link like chain links.
            verts.append((cx + a, cy + b, cz + c) if axis == 0 else (cx + a, cy + c, cz + b))
    idx = lambda i, j: (i % majors) * minors + j % minors
    for i in range(majors):
        for j in range(minors):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i, j + 1), idx(i + 1, j + 1)
            faces += [(a, b, d), (a, d, c)]
    return verts, faces


def main():
    kind, k, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    parts = []
    if kind == "disjoint":
        side = math.ceil(k ** (1 / 3))
        for n in range(k):
            x, y, z = n % side, (n // side) % side, n // (side * side)
            parts.append(sphere(3.0 * x, 3.0 * y, 3.0 * z, 1.0))
    elif kind == "chain":
        # Chains of up to 8 links, laid out on a square grid so the box stays compact.
        rows = math.ceil(k / 8)
        side = math.ceil(math.sqrt(rows))
        for n in range(k):
            row, link = n // 8, n % 8
            parts.append(torus(1.5 * link, 3.0 * (row % side), 3.0 * (row // side), 1.0, 0.3, link % 2))
    else:
        sys.exit("kind must be disjoint or chain")
    with open(out, "w") as f:
        base = 1
        for verts, faces in parts:
            for v in verts:
                f.write("v %.6f %.6f %.6f\n" % v)
            for a, b, c in faces:
                f.write("f %d %d %d\n" % (a + base, b + base, c + base))
            base += len(verts)


if __name__ == "__main__":
    main()
