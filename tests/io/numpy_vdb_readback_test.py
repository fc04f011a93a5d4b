"""The CLI's .npy, .npz and .vdb outputs read back by numpy and by OpenVDB's Python module
(Debian's python3-numpy, python3-openvdb), compared voxel for voxel with its raw output (whose
layout io_tests check with a reader of their own) on grids that are neither cubic nor at the
origin.

usage: numpy_vdb_readback_test.py VOXELIZE_BINARY DATA_DIR
"""
import json
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import numpy as np
import pyopenvdb

VOXELIZE = sys.argv[1] if len(sys.argv) > 1 else "voxelize"
DATA = Path(sys.argv[2] if len(sys.argv) > 2 else "tests/data")


def voxelize(mesh: Path, out: Path, *flags: str) -> dict:
    """Runs `voxelize --local` writing every format under test; returns the raw volume and grid."""
    outputs = []
    for ext in ("raw", "npy", "npz", "vdb"):
        outputs += ["-o", str(out.with_suffix("." + ext))]
    subprocess.run([VOXELIZE, str(mesh), "--local", *outputs, *flags], check=True,
                   capture_output=True, text=True)
    sidecar = json.loads(out.with_suffix(".raw.json").read_text())
    nx, ny, nz = sidecar["dims"]
    raw = np.fromfile(out.with_suffix(".raw"), np.uint8).reshape(nz, ny, nx).transpose(2, 1, 0)
    return {"volume": raw, "origin": np.array(sidecar["origin"]), "voxel_size": sidecar["voxel_size"]}


class ReadBack(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.out = Path(self.dir.name) / "v"

    def tearDown(self):
        self.dir.cleanup()

    def check_all(self, mesh: Path, *flags: str, grid_name: str = "solid"):
        truth = voxelize(mesh, self.out, *flags)
        volume, origin, size = truth["volume"], truth["origin"], truth["voxel_size"]
        self.assertGreater(volume.sum(), 0, "the case must have solid voxels")
        self.assertNotEqual(len(set(volume.shape)), 1, "the grid must not be cubic")
        self.assertTrue(np.all(origin != 0), "the grid must not start at the origin")

        npy = np.load(self.out.with_suffix(".npy"))
        self.assertEqual(npy.dtype, np.uint8)
        self.assertEqual(npy.shape, volume.shape)
        self.assertTrue(np.array_equal(npy, volume))

        with np.load(self.out.with_suffix(".npz")) as npz:
            self.assertEqual(sorted(npz.files), ["origin", "volume", "voxel_size"])
            self.assertTrue(np.array_equal(npz["volume"], volume))
            self.assertTrue(np.array_equal(npz["origin"], origin))  # exact: both from one double
            self.assertEqual(npz["voxel_size"].shape, ())
            self.assertEqual(float(npz["voxel_size"]), size)

        grid = pyopenvdb.read(str(self.out.with_suffix(".vdb")), grid_name)
        self.assertEqual(grid.gridClass, "fog volume")
        self.assertEqual(grid.activeVoxelCount(), int(volume.sum()))
        dense = np.zeros(volume.shape, np.float32)
        grid.copyToArray(dense, ijk=(0, 0, 0))
        self.assertTrue(np.array_equal(dense, volume.astype(np.float32)))
        # Every active voxel lies inside the grid (nothing beyond what the dense copy saw).
        (imin, jmin, kmin), (imax, jmax, kmax) = grid.evalActiveVoxelBoundingBox()
        self.assertGreaterEqual(min(imin, jmin, kmin), 0)
        self.assertTrue(np.all(np.array([imax, jmax, kmax]) < np.array(volume.shape)))
        for ijk in [(0, 0, 0), tuple(int(n) - 1 for n in volume.shape), tuple(np.argwhere(volume)[0])]:
            world = np.array(grid.transform.indexToWorld(tuple(float(i) for i in ijk)))
            center = origin + (np.array(ijk) + 0.5) * size
            self.assertTrue(np.allclose(world, center, rtol=0, atol=1e-9 * size), (ijk, world, center))
        self.assertEqual(grid["voxelize_dims"], tuple(volume.shape))
        self.assertEqual(grid["voxelize_solid_voxels"], int(volume.sum()))
        self.assertEqual(grid["voxelize_source"], str(mesh))
        return grid

    def test_bunny_solid(self):
        grid = self.check_all(DATA / "bunny.obj", "-r", "64", "--padding", "2")
        self.assertEqual(grid["voxelize_mode"], "solid")
        self.assertEqual(grid["voxelize_method"], "grouped")

    def test_teapot_surface_mode_names_the_grid_surface(self):
        grid = self.check_all(DATA / "teapot.obj", "-r", "72", "--mode", "surface",
                              grid_name="surface")
        self.assertEqual(grid["voxelize_mode"], "surface")

    def test_spider_solid_and_surface_keeps_the_surface_as_its_own_grid(self):
        mesh = DATA / "spider.obj"
        self.check_all(mesh, "-r", "60", "--mode", "solid+surface")  # "solid": the union
        union = np.load(self.out.with_suffix(".npy"))
        surface_only = voxelize(mesh, Path(self.dir.name) / "s", "-r", "60", "--mode", "surface")
        grid = pyopenvdb.read(str(self.out.with_suffix(".vdb")), "surface")
        self.assertEqual(grid.gridClass, "fog volume")
        dense = np.zeros(union.shape, np.float32)
        grid.copyToArray(dense, ijk=(0, 0, 0))
        self.assertTrue(np.array_equal(dense, surface_only["volume"].astype(np.float32)))
        self.assertEqual(grid.activeVoxelCount(), int(surface_only["volume"].sum()))
        self.assertTrue(np.all(union >= surface_only["volume"]), "the union holds the surface")
        self.assertLess(grid.activeVoxelCount(), int(union.sum()), "and more than the surface")
        self.assertEqual(len(pyopenvdb.readAllGridMetadata(str(self.out.with_suffix(".vdb")))), 2)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
