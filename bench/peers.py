#!/usr/bin/env python3
"""Other voxelizers from Debian on the same mesh and grid as ours, scored against the truth.

usage: peers.py MESH.obj TRUTH.binvox OURS_SOLID.binvox OURS_SURFACE.binvox
Prints one JSON object: for OpenVDB (solid, from its signed level set) and Open3D (surface
voxels) the time, the voxel count and the IoU against the winding-number truth (solid) or our
conservative surface (surface). Run with Debian's python3 (python3-openvdb, python3-open3d,
python3-numpy).
"""
import json
import os
import sys
import time

import numpy as np


def read_binvox(path):
    """-> (occupancy [x][y][z] as bool, translate, scale)"""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"data\n") + 5
    header = {}
    for line in data[:end].decode().split("\n"):
        parts = line.split()
        if parts and parts[0] in ("dim", "translate", "scale"):
            header[parts[0]] = [float(v) for v in parts[1:]]
    d = [int(v) for v in header["dim"]]
    runs = np.frombuffer(data[end:], dtype=np.uint8).reshape(-1, 2)
    flat = np.repeat(runs[:, 0].astype(bool), runs[:, 1].astype(np.int64))
    # binvox order: x slowest, then z, then y fastest.
    vol = flat.reshape(d[0], d[2], d[1]).transpose(0, 2, 1)
    return vol, np.array(header["translate"]), header["scale"][0]


def iou(a, b):
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0


def main():
    mesh_path, truth_path, solid_path, surface_path = sys.argv[1:5]
    truth, origin, scale = read_binvox(truth_path)
    ours_solid, _, _ = read_binvox(solid_path)
    ours_surface, _, _ = read_binvox(surface_path)
    d = truth.shape[0]
    voxel = scale / d
    result = {"dim": d, "ours_solid_iou": iou(ours_solid, truth), "truth_solid": int(truth.sum())}

    import open3d as o3d
    mesh = o3d.io.read_triangle_mesh(mesh_path)
    points = np.asarray(mesh.vertices, dtype=np.float64)
    triangles = np.asarray(mesh.triangles, dtype=np.int64)

    import pyopenvdb as vdb
    # Voxel (i,j,k)'s center is at index (i,j,k): shift by the grid's first center.
    shifted = (points - (origin + 0.5 * voxel)).astype(np.float32)
    t = time.perf_counter()
    grid = vdb.FloatGrid.createLevelSetFromPolygons(
        shifted, triangles=triangles.astype(np.uint32), transform=vdb.createLinearTransform(voxelSize=voxel),
        halfWidth=3.0)
    dense = np.zeros((d, d, d), dtype=np.float32)
    grid.copyToArray(dense, ijk=(0, 0, 0))
    vdb_ms = 1e3 * (time.perf_counter() - t)
    vdb_solid = dense < 0
    result["openvdb"] = {"ms": vdb_ms, "solid": int(vdb_solid.sum()), "solid_iou": iou(vdb_solid, truth)}

    # Its cost grows with triangles x voxels per triangle box (57 s for the 3.7k-triangle bunny at
    # 128^3 here): above the limit it is skipped, not waited for.
    limit = int(os.environ.get("OPEN3D_MAX_TRIANGLES", "5000"))
    if len(triangles) > limit:
        result["open3d"] = {"skipped": "%d triangles, over OPEN3D_MAX_TRIANGLES=%d" % (len(triangles), limit)}
        print(json.dumps(result))
        return
    # Open3D tests a voxel-sized box centered at min_bound + index * voxel_size: pass our first
    # voxel's center so that its index (i,j,k) is our voxel (i,j,k).
    t = time.perf_counter()
    grid3d = o3d.geometry.VoxelGrid.create_from_triangle_mesh_within_bounds(
        mesh, voxel, origin + 0.5 * voxel, origin + scale + 0.5 * voxel)
    o3d_ms = 1e3 * (time.perf_counter() - t)  # the C++ call only, not the Python loop below
    idx = np.array([v.grid_index for v in grid3d.get_voxels()], dtype=np.int64).reshape(-1, 3)
    surface = np.zeros((d, d, d), dtype=bool)
    inside = np.all((idx >= 0) & (idx < d), axis=1)
    surface[tuple(idx[inside].T)] = True
    result["open3d"] = {"ms": o3d_ms, "surface": int(surface.sum()),
                        "surface_iou_vs_ours": iou(surface, ours_surface),
                        "ours_surface": int(ours_surface.sum())}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
