"""The CLI's .npy, .npz and .vdb outputs read back by numpy and by OpenVDB's Python module
(Debian's python3-numpy, python3-openvdb), compared voxel for voxel with its raw output (whose
layout io_tests check with a reader of their own) on grids that are neither cubic nor at the
origin. The .npy, .nrrd and .png written slab by slab (no whole-volume output beside them) are
the files the whole-volume path writes; the .nrrd is read as pynrrd + its header would.

usage: numpy_vdb_readback_test.py VOXELIZE_BINARY DATA_DIR
"""
import json
import shutil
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


def read_nrrd(path: Path):
    """A raw uint8 NRRD as a reader honouring the header sees it: the first of "sizes" is the
    fastest axis, and "space directions" say which world axis each one is. Returns the samples
    indexed [x, y, z] and the space origin."""
    data = path.read_bytes()
    end = data.index(b"\n\n")
    lines = data[:end].decode().split("\n")
    assert lines[0] == "NRRD0004", lines[0]
    fields = dict(line.split(": ", 1) for line in lines[1:] if line and not line.startswith("#"))
    assert fields["type"] in ("uint8", "unsigned char") and fields["encoding"] == "raw", fields
    sizes = [int(n) for n in fields["sizes"].split()]
    directions = [np.array([float(c) for c in d.strip("()").split(",")])
                  for d in fields["space directions"].split()]
    samples = np.frombuffer(data[end + 2:], np.uint8).reshape(sizes[::-1]).transpose(2, 1, 0)
    world_axes = [int(np.flatnonzero(d)[0]) for d in directions]  # of nrrd axes 0, 1, 2
    assert sorted(world_axes) == [0, 1, 2], directions
    for d, axis in zip(directions, world_axes):
        assert np.count_nonzero(d) == 1 and d[axis] > 0, directions
    origin = np.array([float(c) for c in fields["space origin"].strip("()").split(",")])
    return np.moveaxis(samples, [0, 1, 2], world_axes), origin, directions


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

    def test_streamed_npy_nrrd_and_png_are_the_whole_volume_files(self):
        mesh, flags = DATA / "bunny.obj", ("-r", "70", "--padding", "1")
        truth = voxelize(mesh, self.out, *flags)  # .raw beside them: the whole-volume path
        whole = Path(self.dir.name) / "whole"
        subprocess.run([VOXELIZE, str(mesh), "--local", "-o", str(whole.with_suffix(".nrrd")),
                        "-o", str(whole.with_suffix(".png")), "-o", str(self.out.with_suffix(".raw")),
                        *flags], check=True, capture_output=True, text=True)
        streamed = Path(self.dir.name) / "streamed"
        # Only streaming formats: written slab by slab as the engine makes them.
        subprocess.run([VOXELIZE, str(mesh), "--local", "--quiet",
                        *(a for e in (".npy", ".nrrd", ".png") for a in ("-o", str(streamed.with_suffix(e)))),
                        *flags], check=True, capture_output=True, text=True)
        self.assertEqual(streamed.with_suffix(".npy").read_bytes(), self.out.with_suffix(".npy").read_bytes())
        self.assertEqual(streamed.with_suffix(".png").read_bytes(), whole.with_suffix(".png").read_bytes())
        self.assertEqual(streamed.with_suffix(".nrrd").read_bytes(), whole.with_suffix(".nrrd").read_bytes())
        volume, origin, directions = read_nrrd(streamed.with_suffix(".nrrd"))
        self.assertNotEqual(len(set(volume.shape)), 1, "the grid must not be cubic")
        self.assertTrue(np.array_equal(volume, truth["volume"]))
        size = truth["voxel_size"]
        self.assertTrue(np.allclose(origin, truth["origin"] + 0.5 * size, rtol=0, atol=1e-12))
        self.assertEqual([float(np.max(d)) for d in directions], [size] * 3)

    @unittest.skipUnless(shutil.which("teem-unu"), "teem's unu (Debian's teem-apps) is not installed")
    def test_teem_permutes_the_nrrd_back_to_the_raw_layout(self):
        mesh, flags = DATA / "teapot.obj", ("-r", "50")
        truth = voxelize(mesh, self.out, *flags)
        nrrd = self.out.with_suffix(".nrrd")
        subprocess.run([VOXELIZE, str(mesh), "--local", "--quiet", "-o", str(nrrd), *flags], check=True)
        permuted = Path(self.dir.name) / "xfast.nrrd"
        subprocess.run(["teem-unu", "permute", "-i", str(nrrd), "-p", "2", "1", "0", "-o", str(permuted)],
                       check=True)
        volume, origin, directions = read_nrrd(permuted)  # now x fastest, diagonal directions
        self.assertEqual([int(np.flatnonzero(d)[0]) for d in directions], [0, 1, 2])
        self.assertTrue(np.array_equal(volume, truth["volume"]))
        self.assertTrue(np.allclose(origin, truth["origin"] + 0.5 * truth["voxel_size"], rtol=0, atol=1e-12))
        data = permuted.read_bytes()
        self.assertEqual(data[data.index(b"\n\n") + 2:], self.out.with_suffix(".raw").read_bytes())


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
