// The GL backend's vote on the device gives the voxels of its pass-by-pass path (every pass read
// back, voted on the host), for every vote, method, mode and x range, whole or in chunks, and
// reads back one output volume (plus the leak masks for the winding vote) instead of slicemaps.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "gpu/gl/gl_slice_backend.h"
#include "io/mesh_loading.h"
#include "tests/gpu/engine_test_util.h"
#include "tests/support/shapes.h"
#include "tests/support/test_egl_device.h"

namespace voxel::gpu {
namespace {

using testing::FitOrDie;

class GlDeviceVoteTest : public ::testing::Test {
 protected:
  void SetUp() override {
    StatusOr<std::unique_ptr<GlSliceBackend>> backend = GlSliceBackend::Create(TestEglDevice());
    if (!backend.ok()) GTEST_SKIP() << "no EGL device: " << backend.status().ToString();
    gl_ = backend.value().get();
    voxelizer_ = std::make_unique<Voxelizer>(std::move(backend).value());
  }

  VoxelizeResult Run(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options,
                     bool device_vote) {
    gl_->set_device_vote(device_vote);
    StatusOr<VoxelizeResult> result = voxelizer_->Voxelize(mesh, grid, options, CancelToken());
    gl_->set_device_vote(true);
    EXPECT_TRUE(result.ok()) << result.status().ToString();
    return result.ok() ? std::move(result).value() : VoxelizeResult{BitVolume(grid.dims), {}};
  }

  // Every vote, method and mode, on the whole grid and on x ranges, with the device's chunk
  // budget at `chunk_bytes`.
  void ExpectSameAsHostVote(const Mesh& mesh, const Grid& grid, const std::string& name,
                            uint64_t chunk_bytes = GlSliceBackend::kVoteChunkBytes) {
    gl_->set_vote_chunk_bytes(chunk_bytes);
    const uint32_t nx = grid.dims.x;
    const std::vector<std::pair<uint32_t, uint32_t>> ranges = {
        {0, UINT32_MAX}, {nx / 3, 2 * nx / 3 + 1}, {nx / 2, nx / 2 + 1}};
    struct Case {
      Method method;
      Mode mode;
      Vote vote;
    };
    std::vector<Case> cases;
    for (Vote vote : {Vote::kPlain, Vote::kLeakAware, Vote::kWinding}) {
      for (Method method : {Method::kGrouped, Method::kTraditional, Method::kAxisX, Method::kAxisY,
                            Method::kAxisZ})
        cases.push_back({method, Mode::kSolid, vote});
      cases.push_back({Method::kGrouped, Mode::kSolidAndSurface, vote});
    }
    cases.push_back({Method::kGrouped, Mode::kSurface, Vote::kLeakAware});
    for (const Case& c : cases)
      for (const auto& [begin, end] : ranges) {
        VoxelizeOptions options;
        options.method = c.method;
        options.mode = c.mode;
        options.vote = c.vote;
        options.x_begin = begin;
        options.x_end = end;
        const VoxelizeResult host = Run(mesh, grid, options, false);
        const VoxelizeResult device = Run(mesh, grid, options, true);
        EXPECT_EQ(device.volume, host.volume)
            << name << " method " << int(c.method) << " mode " << int(c.mode) << " vote "
            << int(c.vote) << " x [" << begin << ", " << end << "): " << device.volume.Count()
            << " solid on the device, " << host.volume.Count() << " on the host";
        EXPECT_EQ(device.stats.solid_voxels, host.stats.solid_voxels);
        EXPECT_EQ(device.stats.winding_evaluations, host.stats.winding_evaluations);
      }
    gl_->set_vote_chunk_bytes(GlSliceBackend::kVoteChunkBytes);
    std::printf("[ %s ] %llu solid (grouped, leak-aware)\n", name.c_str(),
                (unsigned long long)Run(mesh, grid, VoxelizeOptions(), true).volume.Count());
  }

  GlSliceBackend* gl_ = nullptr;
  std::unique_ptr<Voxelizer> voxelizer_;
};

Mesh OpenSphere() {  // a sphere with a hole: its columns through the hole leak
  const Mesh sphere = MakeUvSphere({0.1, -0.2, 0.3}, 1.0, 32, 16);
  return RemoveTriangles(sphere, 40, 12);
}

TEST_F(GlDeviceVoteTest, ClosedShapesVoteAsOnTheHost) {
  Mesh mesh = MakeTorus({0, 0, 0}, 1.0, 0.35, 48, 16);
  AppendMesh(mesh, MakeUvSphere({0.9, 0.2, 0.1}, 0.5, 24, 12));
  ExpectSameAsHostVote(mesh, FitOrDie(mesh, 40), "torus and sphere");
}

TEST_F(GlDeviceVoteTest, OpenShapesVoteAsOnTheHost) {
  Mesh mesh = OpenSphere();
  AppendMesh(mesh, MakeBoxWithoutFace({0.5, 0.5, 0.5}, {1.5, 1.2, 1.4}, BoxFace(0)));
  ExpectSameAsHostVote(mesh, FitOrDie(mesh, 44), "open sphere and box");
}

TEST_F(GlDeviceVoteTest, ChunksOfFewSlabsVoteAsOnTheHost) {
  // Budgets that cut the grid into chunks of 8 slabs and of one slab: the X axis is drawn per
  // chunk, its crossing parity in a range of its own.
  Mesh mesh = OpenSphere();
  AppendMesh(mesh, MakeTorus({0.2, 0.1, 0}, 0.8, 0.25, 32, 12));
  const Grid grid = FitOrDie(mesh, 40);
  ExpectSameAsHostVote(mesh, grid, "open sphere and torus, chunks of 8", 12 * 8 * 40 * 40 / 8 + 4096);
  ExpectSameAsHostVote(mesh, grid, "open sphere and torus, chunks of 1", 1);
}

TEST_F(GlDeviceVoteTest, AxisLongerThanOneRangeVotesAsOnTheHost) {
  // 1100 slices along x: two bit ranges per X draw (and per chunk when chunked).
  Mesh rod = OpenSphere();
  for (glm::vec3& p : rod.positions) p.x *= 40.0f;
  Grid grid;
  grid.dims = {1100, 20, 20};
  grid.origin = {-40.5, -1.3, -0.8};
  grid.voxel_size = 81.0 / 1100;
  ExpectSameAsHostVote(rod, grid, "1100x20x20");
  ExpectSameAsHostVote(rod, grid, "1100x20x20 in chunks", 2 << 20);
}

class GlDeviceVoteMeshTest : public GlDeviceVoteTest,
                             public ::testing::WithParamInterface<const char*> {};

TEST_P(GlDeviceVoteMeshTest, BundledMeshVotesAsOnTheHost) {
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/" + GetParam());
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  ExpectSameAsHostVote(*mesh, FitOrDie(*mesh, 48), GetParam());
  // Unpadded: crossings beyond the last voxel center put the crossing parity one past the grid.
  ExpectSameAsHostVote(*mesh, FitOrDie(*mesh, 40, 0), std::string(GetParam()) + " unpadded",
                       64 << 10);
}

INSTANTIATE_TEST_SUITE_P(Meshes, GlDeviceVoteMeshTest,
                         ::testing::Values("bunny.obj", "teapot.obj", "spider.obj", "car.obj",
                                           "test_nm.obj"));

TEST_F(GlDeviceVoteTest, ReadsBackOneOutputVolume) {
  Mesh mesh = OpenSphere();
  const Grid grid = FitOrDie(mesh, 48);
  VoxelizeOptions options;
  options.crop_to_mesh = false;  // the job's grid is the caller's: one volume is its bytes
  const uint64_t volume_bytes = BitVolume(grid.dims).word_count() * sizeof(uint64_t);
  uint64_t masks = 0;
  for (int axis = 0; axis < 3; ++axis)
    masks += MakeColumnMask(axis, grid).word_count() * sizeof(uint64_t);
  for (Vote vote : {Vote::kPlain, Vote::kLeakAware, Vote::kWinding}) {
    options.vote = vote;
    const VoxelizeResult device = Run(mesh, grid, options, true);
    EXPECT_EQ(device.stats.readback_bytes, volume_bytes + (vote == Vote::kWinding ? masks : 0))
        << "vote " << int(vote);
    const VoxelizeResult host = Run(mesh, grid, options, false);
    EXPECT_GE(host.stats.readback_bytes, 3 * volume_bytes) << "vote " << int(vote);
  }
  // In chunks: still one volume, each chunk's slabs once.
  gl_->set_vote_chunk_bytes(64 << 10);
  options.vote = Vote::kLeakAware;
  EXPECT_EQ(Run(mesh, grid, options, true).stats.readback_bytes, volume_bytes);
  gl_->set_vote_chunk_bytes(GlSliceBackend::kVoteChunkBytes);
}

TEST_F(GlDeviceVoteTest, KeptBuffersAreCountedAndTrimmed) {
  const Mesh mesh = OpenSphere();
  const Grid grid = FitOrDie(mesh, 48);
  ASSERT_TRUE(voxelizer_->Voxelize(mesh, grid, VoxelizeOptions(), CancelToken()).ok());
  const uint64_t kept = gl_->KeptBytes();
  EXPECT_GE(kept, 3 * BitVolume(grid.dims).word_count() * sizeof(uint64_t) / 2);
  gl_->Trim(0);
  EXPECT_EQ(gl_->KeptBytes(), 0u);
  StatusOr<VoxelizeResult> again = voxelizer_->Voxelize(mesh, grid, VoxelizeOptions(), CancelToken());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->volume, Run(mesh, grid, VoxelizeOptions(), false).volume);
}

}  // namespace
}  // namespace voxel::gpu
