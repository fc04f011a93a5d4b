"""voxelizer_client against a live voxelizer-server: voxel for voxel what `voxelize --local`
makes of the same file and options, and the server's errors as VoxelizerError."""

import socket
import unittest

import grpc
import numpy as np

import voxelizer_client as vc
from live_server import ServerTestCase, data, local_voxels


class AgainstLocal(ServerTestCase):
    def assert_same_as_local(self, result: vc.VoxelizeResult, mesh, *flags: str) -> None:
        local, meta = local_voxels(mesh, self.work, *flags)
        self.assertEqual(list(result.shape), meta["dims"])
        self.assertEqual(list(result.origin), meta["origin"])
        self.assertEqual(result.voxel_size, meta["voxel_size"])
        self.assertEqual(result.stats.solid_voxels, meta["solid_voxels"])
        self.assertGreater(result.stats.solid_voxels, 0)
        np.testing.assert_array_equal(result.volume, local)

    def test_obj_encoded_by_draco_encoder_matches_local(self):
        mesh = data("bunny.obj")
        result = vc.voxelize(mesh, 64, target=self.server.target, timeout=60)
        self.assertEqual(result.volume.dtype, np.bool_)
        self.assertEqual(result.stats.triangles, 3674)
        self.assertIn("total", result.stats.stage_ms)
        self.assert_same_as_local(result, mesh, "-r", "64")

    def test_drc_sent_as_it_is_matches_local(self):
        mesh = data("teapot.drc")
        result = vc.voxelize(str(mesh), 64, target=self.server.target, timeout=60)
        self.assert_same_as_local(result, mesh, "-r", "64")

    def test_non_cubic_offset_grid_with_options_matches_local(self):
        # A box cutting the mesh off-center, set by voxel size, padded, solid+surface, plain vote.
        mesh = data("spider.obj")
        bounds = ((-10.0, -5.0, -20.0), (25.0, 12.0, 30.0))
        result = vc.voxelize(mesh, voxel_size=0.75, bounds=bounds, padding=2,
                             mode="solid+surface", vote="plain", target=self.server.target,
                             timeout=60)
        self.assertEqual(len(set(result.shape)), 3)
        self.assert_same_as_local(result, mesh, "--voxel-size", "0.75", "--bounds",
                                  *map(str, bounds[0] + bounds[1]), "--padding", "2",
                                  "--mode", "solid+surface", "--vote", "plain")

    def test_cubic_grid_matches_local(self):
        mesh = data("car.obj")
        result = vc.voxelize(mesh, 40, cubic=True, method="traditional",
                             target=self.server.target, timeout=60)
        self.assertEqual(result.shape, (40, 40, 40))
        self.assert_same_as_local(result, mesh, "-r", "40", "--cubic", "--method", "traditional")

    def test_mesh_given_as_bytes_is_the_file_given_by_path(self):
        mesh = data("teapot.drc")
        with vc.VoxelizerClient(self.server.target) as client:
            by_path = client.voxelize(mesh, 32, timeout=60)
            by_bytes = client.voxelize(mesh.read_bytes(), 32, timeout=60)
            # A tiny chunk size: many mesh_chunk messages reassembled in order.
            chunked = client.voxelize(mesh.read_bytes(), 32, chunk_bytes=100, timeout=60)
        np.testing.assert_array_equal(by_bytes.volume, by_path.volume)
        np.testing.assert_array_equal(chunked.volume, by_path.volume)
        self.assertEqual(by_bytes.origin, by_path.origin)
        self.assertGreater(by_path.stats.solid_voxels, 0)

    def test_progress_reaches_the_callback(self):
        seen = []
        vc.voxelize(data("bunny.obj"), 48, target=self.server.target, timeout=60,
                    progress=lambda stage, fraction: seen.append((stage, fraction)))
        stages = [stage for stage, _ in seen]
        self.assertIn("voxelizing", stages)
        self.assertEqual(seen[-1], ("download", 1.0))

    def test_server_info(self):
        info = vc.server_info(self.server.target, timeout=30)
        self.assertEqual(info.workers, 1)
        self.assertEqual(list(info.devices), ["cpu"])
        self.assertGreater(info.limits.max_resolution, 0)


class Errors(ServerTestCase):
    def assert_status(self, code, pattern, mesh, *args, **kwargs):
        with self.assertRaisesRegex(vc.VoxelizerError, pattern) as caught:
            vc.voxelize(mesh, *args, target=self.server.target, timeout=60, **kwargs)
        self.assertEqual(caught.exception.code, code)
        return caught.exception

    def test_resolution_zero_is_invalid_argument_naming_the_field(self):
        error = self.assert_status(grpc.StatusCode.INVALID_ARGUMENT, "resolution",
                                   data("teapot.drc"), 0)
        self.assertIn("options.resolution", error.details)
        self.assertIsNone(error.retry_pushback)

    def test_garbage_bytes_are_invalid_argument_from_the_decoder(self):
        self.assert_status(grpc.StatusCode.INVALID_ARGUMENT, "mesh: .*Draco",
                           b"not a draco file at all", 16)

    def test_inverted_bounds_are_invalid_argument(self):
        self.assert_status(grpc.StatusCode.INVALID_ARGUMENT, "options.bounds",
                           data("teapot.drc"), 16, bounds=((0, 0, 0), (-1, 1, 1)))

    def test_the_server_serves_on_after_errors(self):
        self.test_garbage_bytes_are_invalid_argument_from_the_decoder()
        result = vc.voxelize(data("teapot.drc"), 16, target=self.server.target, timeout=60)
        self.assertGreater(result.stats.solid_voxels, 0)

    def test_a_grid_over_the_client_limit_is_cancelled_and_the_server_serves_on(self):
        with self.assertRaisesRegex(vc.VoxelizerError, "max_voxels") as caught:
            vc.voxelize(data("teapot.drc"), 64, target=self.server.target, timeout=60,
                        limits=vc.ClientLimits(max_voxels=1000))
        self.assertEqual(caught.exception.code, grpc.StatusCode.RESOURCE_EXHAUSTED)
        result = vc.voxelize(data("teapot.drc"), 16, target=self.server.target, timeout=60)
        self.assertGreater(result.stats.solid_voxels, 0)

    def test_no_server_is_unavailable(self):
        with socket.socket() as s:  # a port nothing listens on once closed
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        with self.assertRaises(vc.VoxelizerError) as caught:
            vc.voxelize(data("teapot.drc"), 16, target=f"127.0.0.1:{port}", timeout=30)
        self.assertEqual(caught.exception.code, grpc.StatusCode.UNAVAILABLE)

    def test_mesh_problems_found_before_sending(self):
        with self.assertRaises(FileNotFoundError):
            vc.voxelize(self.work / "missing.obj", 16, target=self.server.target)
        garbage = self.work / "garbage.obj"
        garbage.write_text("this is not an obj file\n")
        with self.assertRaisesRegex(vc.MeshEncodeError, "draco_encoder could not encode") as caught:
            vc.voxelize(garbage, 16, target=self.server.target)
        self.assertEqual(caught.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        with self.assertRaises(vc.MeshEncodeError) as caught:
            vc.voxelize(data("bunny.obj"), 16, target=self.server.target,
                        draco_encoder=str(self.work / "no-such-encoder"))
        self.assertEqual(caught.exception.code, grpc.StatusCode.FAILED_PRECONDITION)

    def test_bad_arguments_are_value_errors(self):
        for kwargs in ({}, {"resolution": 8, "voxel_size": 1.0}, {"resolution": 8, "mode": "x"}):
            with self.subTest(kwargs=kwargs), self.assertRaises(ValueError):
                vc.voxelize(data("teapot.drc"), target=self.server.target, **kwargs)


if __name__ == "__main__":
    unittest.main()
