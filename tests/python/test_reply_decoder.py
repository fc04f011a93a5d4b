"""ReplyDecoder against streams made here by a reference encoder written from the proto's
words (pure Python runs and bit packing, no code shared with the decoder): round trips, and
every way a reply can break its grammar or its check."""

import time
import unittest
import zlib

import grpc
import numpy as np

from voxelizer_client import ClientLimits, CorruptStreamError, ReplyDecoder, VoxelizerError
from voxelizer_client._proto import pb


def voxel_order(volume: np.ndarray) -> list[bool]:
    """x slowest, then z, then y fastest."""
    nx, ny, nz = volume.shape
    return [bool(volume[x, y, z]) for x in range(nx) for z in range(nz) for y in range(ny)]


def runs_of(voxels: list[bool]) -> list[int]:
    """Alternating empty/solid run lengths starting with empty (zero first run if solid)."""
    runs, current, length = [], False, 0
    for v in voxels:
        if v != current:
            runs.append(length)
            current, length = v, 0
        length += 1
    runs.append(length)
    return runs


def crc_of(voxels: list[bool]) -> int:
    """8 voxels per byte, first voxel in the least significant bit, last byte zero-padded."""
    packed = bytearray((len(voxels) + 7) // 8)
    for i, v in enumerate(voxels):
        packed[i // 8] |= int(v) << (i % 8)
    return zlib.crc32(bytes(packed))


def header(shape: tuple[int, int, int]) -> pb.VoxelizeResponse:
    nx, ny, nz = shape
    return pb.VoxelizeResponse(header=pb.VolumeHeader(
        nx=nx, ny=ny, nz=nz, origin=pb.Vec3(x=1.5, y=-2.0, z=0.25), voxel_size=0.5,
        groups=1, passes=3, job_id="test"))


def encode(volume: np.ndarray, slabs_per_message: int = 1) -> list[pb.VoxelizeResponse]:
    """The messages a server would send for ``volume``."""
    nx = volume.shape[0]
    messages = [header(volume.shape)]
    for begin in range(0, nx, slabs_per_message):
        end = min(nx, begin + slabs_per_message)
        messages.append(pb.VoxelizeResponse(runs=pb.VoxelRuns(
            x_begin=begin, x_end=end, runs=runs_of(voxel_order(volume[begin:end])))))
    voxels = voxel_order(volume)
    messages.append(pb.VoxelizeResponse(summary=pb.VolumeSummary(
        solid_voxels=sum(voxels), crc32=crc_of(voxels), stage_ms={"total": 1.0})))
    return messages


def decode(messages, **kwargs):
    decoder = ReplyDecoder(**kwargs)
    for message in messages:
        decoder.add(message)
    return decoder.finish()


def random_volume(shape, seed, density=0.4) -> np.ndarray:
    return np.random.default_rng(seed).random(shape) < density


class RoundTrip(unittest.TestCase):
    def test_decodes_what_was_encoded_for_odd_shapes_and_message_sizes(self):
        # ny * nz not a multiple of 8, so slabs do not start on byte boundaries of the crc.
        for shape in [(1, 1, 1), (3, 5, 7), (6, 3, 2), (4, 9, 1)]:
            for per_message in (1, 2, shape[0]):
                with self.subTest(shape=shape, per_message=per_message):
                    volume = random_volume(shape, seed=sum(shape) + per_message)
                    reply = decode(encode(volume, per_message))
                    self.assertEqual(reply.volume.shape, shape)
                    self.assertEqual(reply.volume.dtype, np.bool_)
                    self.assertTrue(reply.volume.flags.c_contiguous)
                    np.testing.assert_array_equal(reply.volume, volume)

    def test_index_convention_is_x_y_z(self):
        volume = np.zeros((4, 3, 2), dtype=bool)
        volume[3, 1, 0] = True  # one voxel, away from every axis's zero
        np.testing.assert_array_equal(decode(encode(volume)).volume, volume)

    def test_all_empty_all_solid_and_starting_solid(self):
        for volume in [np.zeros((2, 3, 4), bool), np.ones((2, 3, 4), bool)]:
            np.testing.assert_array_equal(decode(encode(volume)).volume, volume)
        volume = np.zeros((2, 3, 4), bool)
        volume[0, 0, 0] = True
        messages = encode(volume)
        self.assertEqual(messages[1].runs.runs[0], 0)
        np.testing.assert_array_equal(decode(messages).volume, volume)

    def test_zero_runs_inside_a_list_join_their_neighbours(self):
        # How a run over 2^32-1 is sent: max, 0, rest.
        volume = np.zeros((1, 6, 1), bool)
        messages = encode(volume)
        messages[1].runs.runs[:] = [2, 0, 4]
        np.testing.assert_array_equal(decode(messages).volume, volume)

    def test_progress_is_passed_on_and_download_fraction_reaches_one(self):
        volume = random_volume((4, 2, 3), seed=1)
        messages = encode(volume)
        messages.insert(1, pb.VoxelizeResponse(progress=pb.Progress(stage="voxelizing",
                                                                    fraction=0.0)))
        messages.insert(0, pb.VoxelizeResponse(progress=pb.Progress(stage="queued")))
        seen = []
        reply = decode(messages, progress=lambda stage, f: seen.append((stage, f)))
        np.testing.assert_array_equal(reply.volume, volume)
        self.assertEqual(seen[:2], [("queued", 0.0), ("voxelizing", 0.0)])
        self.assertEqual(seen[2:], [("download", (x + 1) / 4) for x in range(4)])

    def test_512_cubed_decodes_in_seconds(self):
        n = 512
        x, y, z = np.ogrid[:n, :n, :n]
        volume = (x - 256) ** 2 + (y - 256) ** 2 + (z - 256) ** 2 < 200 ** 2
        flat = volume.transpose(0, 2, 1).reshape(n, -1)  # voxel order per slab
        messages = [header(volume.shape)]
        for slab in range(n):
            row = flat[slab]
            edges = np.flatnonzero(np.diff(row.astype(np.int8))) + 1
            bounds = np.concatenate(([0], edges, [row.size]))
            runs = np.diff(bounds).tolist()
            if row[0]:
                runs.insert(0, 0)
            messages.append(pb.VoxelizeResponse(runs=pb.VoxelRuns(x_begin=slab, x_end=slab + 1,
                                                                  runs=runs)))
        messages.append(pb.VoxelizeResponse(summary=pb.VolumeSummary(
            solid_voxels=int(volume.sum()),
            crc32=zlib.crc32(np.packbits(flat, axis=None, bitorder="little")))))
        start = time.monotonic()
        reply = decode(messages, limits=ClientLimits(max_voxels=n ** 3))
        seconds = time.monotonic() - start
        np.testing.assert_array_equal(reply.volume, volume)
        self.assertLess(seconds, 10.0)


class BrokenReplies(unittest.TestCase):
    def setUp(self):
        self.volume = random_volume((5, 4, 3), seed=7, density=0.5)
        self.messages = encode(self.volume)  # header, 5 runs, summary

    def assert_corrupt(self, messages, pattern):
        with self.assertRaisesRegex(CorruptStreamError, pattern) as caught:
            decode(messages)
        self.assertEqual(caught.exception.code, grpc.StatusCode.INTERNAL)

    def test_crc_catches_moved_voxels_that_keep_every_count(self):
        runs = self.messages[2].runs.runs
        self.assertGreaterEqual(len(runs), 3)
        # The first solid run moves one voxel later: totals and solid count unchanged.
        runs[0] += 1
        runs[2] -= 1
        self.assertGreaterEqual(runs[2], 0)
        self.assert_corrupt(self.messages, "checksum mismatch")

    def test_tampered_crc(self):
        self.messages[-1].summary.crc32 ^= 1
        self.assert_corrupt(self.messages, "checksum mismatch")

    def test_solid_count_mismatch(self):
        self.messages[-1].summary.solid_voxels += 1
        self.assert_corrupt(self.messages, "solid voxel count mismatch")

    def test_missing_summary(self):
        self.assert_corrupt(self.messages[:-1], "without a summary")

    def test_missing_header(self):
        self.assert_corrupt([], "without a header")

    def test_runs_before_the_header(self):
        self.assert_corrupt(self.messages[1:], "runs before the header")

    def test_a_left_out_slab(self):
        self.assert_corrupt(self.messages[:2] + self.messages[3:], r"leave out slabs \[1, 2\)")

    def test_an_overlapping_slab(self):
        self.assert_corrupt(self.messages[:3] + self.messages[2:], "overlap")

    def test_summary_before_every_slab(self):
        self.assert_corrupt(self.messages[:3] + self.messages[-1:], "summary came after")

    def test_runs_covering_too_few_or_too_many_voxels(self):
        for delta in (-1, 1):
            with self.subTest(delta=delta):
                messages = encode(self.volume)
                messages[1].runs.runs[-1] += delta
                self.assert_corrupt(messages, "cover")

    def test_slab_range_past_the_grid(self):
        self.messages[-2].runs.x_end = 6
        self.assert_corrupt(self.messages, "not a non-empty range")

    def test_a_message_after_the_summary(self):
        self.assert_corrupt(self.messages + self.messages[1:2], "after the summary")

    def test_a_second_header(self):
        self.assert_corrupt(self.messages[:1] + self.messages, "second header")

    def test_an_empty_or_unplaced_grid(self):
        self.messages[0].header.ny = 0
        self.assert_corrupt(self.messages, "empty grid")
        messages = encode(self.volume)
        messages[0].header.voxel_size = float("nan")
        self.assert_corrupt(messages, "not a finite grid")

    def test_a_grid_over_the_clients_limits_is_refused_before_allocating(self):
        for limits in (ClientLimits(max_dim=4), ClientLimits(max_voxels=59)):
            with self.subTest(limits=limits):
                with self.assertRaisesRegex(VoxelizerError, "this client's max_") as caught:
                    decode(self.messages, limits=limits)
                self.assertEqual(caught.exception.code, grpc.StatusCode.RESOURCE_EXHAUSTED)
        decode(self.messages, limits=ClientLimits(max_dim=5, max_voxels=60))


if __name__ == "__main__":
    unittest.main()
