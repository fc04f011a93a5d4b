"""python3 -m voxelizer_client as a program: help, .npy/.npz files np.load reads back equal to
`voxelize --local`, --json, --info, and its exit statuses."""

import json
import subprocess
import sys
import unittest

import numpy as np

from live_server import ServerTestCase, data, local_voxels


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "voxelizer_client", *args],
                          capture_output=True, text=True, timeout=120)


class Help(unittest.TestCase):
    def test_help_exits_zero_and_lists_the_flags(self):
        done = run_cli("--help")
        self.assertEqual(done.returncode, 0, done.stderr)
        for flag in ("--server", "--resolution", "--tls-ca", "--auth-token-file", "--info"):
            self.assertIn(flag, done.stdout)

    def test_usage_errors_exit_two_before_any_call(self):
        for args in ([str(data("teapot.drc")), "-o", "x.npy"],          # no -r / --voxel-size
                     [str(data("teapot.drc")), "-r", "8", "-o", "x.binvox"],
                     ["-r", "8"],                                        # no mesh
                     [str(data("teapot.drc")), "-r", "8", "--tls-cert", "c.pem"]):
            with self.subTest(args=args):
                done = run_cli(*args, "--server", "127.0.0.1:1")
                self.assertEqual(done.returncode, 2, done.stderr)
                self.assertIn("error:", done.stderr)


class AgainstServer(ServerTestCase):
    def test_npy_and_npz_read_back_equal_to_local(self):
        mesh = data("bunny.obj")
        npy, npz = self.work / "bunny.npy", self.work / "bunny.npz"
        done = run_cli(str(mesh), "-r", "64", "--server", self.server.target, "-o", str(npy),
                       "-o", str(npz), "--json")
        self.assertEqual(done.returncode, 0, done.stderr)
        local, meta = local_voxels(mesh, self.work, "-r", "64")

        volume = np.load(npy)
        self.assertEqual(volume.dtype, np.uint8)
        self.assertEqual(list(volume.shape), meta["dims"])
        self.assertTrue(volume.flags.c_contiguous)
        self.assertEqual(set(np.unique(volume)), {0, 1})
        np.testing.assert_array_equal(volume, local.astype(np.uint8))

        with np.load(npz) as archive:
            self.assertEqual(sorted(archive.files), ["origin", "volume", "voxel_size"])
            np.testing.assert_array_equal(archive["volume"], local.astype(np.uint8))
            self.assertEqual(archive["origin"].tolist(), meta["origin"])
            self.assertEqual(float(archive["voxel_size"]), meta["voxel_size"])

        summary = json.loads(done.stdout)
        self.assertEqual(summary["dims"], meta["dims"])
        self.assertEqual(summary["solid_voxels"], meta["solid_voxels"])
        self.assertEqual(summary["origin"], meta["origin"])
        # Written to a temporary name and renamed: nothing else is left beside the outputs.
        self.assertEqual(sorted(p.name for p in self.work.glob("bunny.np*")),
                         ["bunny.npy", "bunny.npz"])

    def test_info_prints_the_servers_json(self):
        done = run_cli("--info", "--server", self.server.target)
        self.assertEqual(done.returncode, 0, done.stderr)
        info = json.loads(done.stdout)
        self.assertEqual(info["workers"], 1)
        self.assertEqual(info["devices"], ["cpu"])

    def test_a_refused_request_exits_one_with_the_servers_message(self):
        out = self.work / "refused.npy"
        done = run_cli(str(data("teapot.drc")), "-r", "0", "--server", self.server.target,
                       "-o", str(out))
        self.assertEqual(done.returncode, 1)
        self.assertIn("INVALID_ARGUMENT", done.stderr)
        self.assertIn("options.resolution", done.stderr)
        self.assertFalse(out.exists())


if __name__ == "__main__":
    unittest.main()
