"""make_options' names for the enums and the result's stats, without a server: the vote names
map to the proto's numbers (the leak-aware vote is the default, 0) and the summary's winding
counts reach VoxelizeStats."""

import unittest

import numpy as np

from voxelizer_client._proto import pb
from voxelizer_client.options import VOTES, make_options
from voxelizer_client.result import make_result


class OptionsTest(unittest.TestCase):
    def test_votes_map_to_their_proto_values(self):
        self.assertEqual(list(VOTES), ["winding", "leak-aware", "plain"])
        self.assertEqual(make_options(resolution=8).vote, pb.VOTE_LEAK_AWARE)
        self.assertEqual(pb.VOTE_LEAK_AWARE, 0)
        self.assertEqual(make_options(resolution=8, vote="leak-aware").vote, 0)
        self.assertEqual(make_options(resolution=8, vote="plain").vote, 1)
        self.assertEqual(make_options(resolution=8, vote="winding").vote, 2)
        with self.assertRaisesRegex(ValueError, "unknown vote 'x'; one of: winding, leak-aware, plain"):
            make_options(resolution=8, vote="x")

    def test_the_summary_winding_counts_reach_the_stats(self):
        header = pb.VolumeHeader(nx=1, ny=1, nz=1, voxel_size=1.0, job_id="j")
        summary = pb.VolumeSummary(solid_voxels=1, winding_evaluations=7, winding_voxels=5,
                                   readback_bytes=9)
        stats = make_result(header, summary, np.ones((1, 1, 1), bool)).stats
        self.assertEqual((stats.winding_evaluations, stats.winding_voxels), (7, 5))
        self.assertEqual(stats.readback_bytes, 9)
        stats = make_result(header, pb.VolumeSummary(), np.zeros((1, 1, 1), bool)).stats
        self.assertEqual((stats.winding_evaluations, stats.winding_voxels), (0, 0))


if __name__ == "__main__":
    unittest.main()
