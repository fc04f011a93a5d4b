// The engine's memory estimate (gpu/job_memory.h) against what a job really allocates: the
// sweep's buffers after the job (their capacities, the job's peak of them), on analytic shapes
// and the bundled bunny, at several resolutions.
#include "gpu/job_memory.h"

#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/mesh_prep.h"
#include "gpu/voxelizer.h"
#include "io/mesh_loading.h"
#include "tests/support/shapes.h"

namespace voxel::gpu {
namespace {

struct Case {
  const char* name;
  Mesh mesh;
};

std::vector<Case> Cases() {
  std::vector<Case> cases;
  cases.push_back({"sphere", MakeUvSphere({0, 0, 0}, 1.0, 96, 48)});
  cases.push_back({"torus", MakeTorus({0.3, -0.2, 0.1}, 1.0, 0.3, 64, 32)});
  Mesh plates = MakeBox({0, 0, 0}, {4, 0.2, 4});
  AppendMesh(plates, MakeBoxWithoutFace({0, 1, 0}, {4, 1.3, 4}, BoxFace::kMaxY));  // open
  cases.push_back({"plates", std::move(plates)});
  StatusOr<Mesh> bunny = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/bunny.obj");
  if (bunny.ok()) cases.push_back({"bunny", std::move(bunny).value()});
  return cases;
}

TEST(JobMemoryTest, SweepEstimateBoundsWhatTheSweepAllocatesWithin2AndAHalfTimes) {
  for (const Case& c : Cases()) {
    for (uint32_t resolution : {64u, 200u, 512u}) {
      GridOptions grid_options;
      grid_options.resolution = resolution;
      StatusOr<Grid> grid = FitGrid(TriangleBounds(c.mesh), grid_options);
      ASSERT_TRUE(grid.ok());
      // The default runs of slabs (one at these sizes), many short runs (as huge grids are), and
      // the three axes collected together until they pass the budget of such runs.
      struct Setting {
        unsigned threads;
        uint64_t runs;
        SweepInput::Together together;
      };
      for (const auto [threads, runs, together] :
           {Setting{1u, kSweepRunCrossings, SweepInput::Together::kAuto},
            Setting{2u, kSweepRunCrossings, SweepInput::Together::kAuto},
            Setting{2u, 20000, SweepInput::Together::kAuto},
            Setting{2u, 20000, SweepInput::Together::kAlways}}) {
        auto backend = std::make_unique<CpuSliceBackend>(threads);
        CpuSliceBackend* cpu = backend.get();
        cpu->set_run_crossings(runs);
        cpu->set_together(together);
        Voxelizer voxelizer(std::move(backend));
        CancelToken never;
        StatusOr<VoxelizeStats> stats = voxelizer.VoxelizeSlabs(
            c.mesh, grid.value(), VoxelizeOptions(), never,
            [](uint32_t, const BitVolume&) { return Status::Ok(); });
        ASSERT_TRUE(stats.ok()) << stats.status().ToString();
        const uint64_t allocated = cpu->last_sweep_bytes();
        const uint64_t estimate =
            EstimateJobBytes(c.mesh, grid.value(), VoxelizeOptions(), {true, threads, runs});
        SCOPED_TRACE(std::string(c.name) + " at " + std::to_string(resolution) + ", " +
                     std::to_string(threads) + " threads, runs of " + std::to_string(runs) +
                     " crossings" + (together == SweepInput::Together::kAlways ? ", together" : "") +
                     ": allocated " + std::to_string(allocated) +
                     " B, estimated " + std::to_string(estimate) + " B");
        EXPECT_GT(allocated, 0u);
        EXPECT_GE(estimate, allocated);
        EXPECT_LE(double(estimate), 2.5 * double(allocated) + double(1 << 20));
      }
    }
  }
}

// A grid far larger than the mesh (a cubic grid around a flat part) costs the window, not the
// grid, under the sweep; the volume model still counts the grid.
TEST(JobMemoryTest, SweepEstimateFollowsTheWindowNotTheGrid) {
  const Mesh slab = MakeBox({0, 0, 0}, {4, 4, 0.1});
  GridOptions grid_options;
  grid_options.resolution = 512;
  StatusOr<Grid> fitted = FitGrid(TriangleBounds(slab), grid_options);
  ASSERT_TRUE(fitted.ok());
  Grid cube = fitted.value();
  cube.dims = glm::uvec3(512);
  const uint64_t sweep = EstimateEngineBytes(slab, cube, VoxelizeOptions(), {true, 2});
  const uint64_t sweep_fitted = EstimateEngineBytes(slab, fitted.value(), VoxelizeOptions(), {true, 2});
  const uint64_t volumes = EstimateEngineBytes(slab, cube, VoxelizeOptions(), {false, 2});
  EXPECT_GE(volumes, JobVolumeBytes(cube));
  EXPECT_LT(double(sweep), 1.1 * double(sweep_fitted));  // the cube adds only a slab per thread
  EXPECT_LT(sweep * 5, volumes);
  VoxelizeOptions surface;
  surface.mode = Mode::kSolidAndSurface;  // makes its volume even on the sweep backend
  EXPECT_GE(EstimateEngineBytes(slab, cube, surface, {true, 2}), JobVolumeBytes(cube));
}

TEST(JobMemoryTest, CrossingsGrowWithTheSquareOfTheResolution) {
  const Mesh sphere = MakeUvSphere({0, 0, 0}, 1.0, 64, 32);
  std::array<uint64_t, 3> at[2];
  for (int i = 0; i < 2; ++i) {
    GridOptions grid_options;
    grid_options.resolution = i == 0 ? 256 : 1024;
    StatusOr<Grid> grid = FitGrid(TriangleBounds(sphere), grid_options);
    ASSERT_TRUE(grid.ok());
    at[i] = EstimateCrossings(sphere, grid.value());
  }
  for (int axis = 0; axis < 3; ++axis) {
    // A sphere's shadow is pi r^2 columns, crossed twice: ~2 * pi * 128^2 at 256.
    EXPECT_GT(at[0][axis], 2 * 3.1 * 128 * 128 * 1.1);
    EXPECT_LT(at[0][axis], 2 * 3.2 * 128 * 128 * 1.1);
    EXPECT_GT(at[1][axis], 15 * at[0][axis]);
    EXPECT_LT(at[1][axis], 17 * at[0][axis]);
  }
}

}  // namespace
}  // namespace voxel::gpu

namespace voxel::gpu {
namespace {

// `count` separate small triangles at random in the unit cube: every edge a boundary edge and
// every triangle an open piece of its own, the worst case for the join of open pieces.
Mesh MakeSoup(uint32_t count, float size, uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  Mesh soup;
  for (uint32_t i = 0; i < count; ++i) {
    const glm::vec3 p(unit(random), unit(random), unit(random));
    soup.positions.push_back(p);
    soup.positions.push_back(p + glm::vec3(size * unit(random), size * unit(random), 0.0f));
    soup.positions.push_back(p + glm::vec3(0.0f, size * unit(random), size * unit(random)));
    soup.triangles.push_back({3 * i, 3 * i + 1, 3 * i + 2});
  }
  return soup;
}

// The join's bytes (PreparedMesh::seam_bytes) against EstimateSeamBytes, for the boundary
// edges CountBoundaryEdges counts, on soups (sparse, and crowded: many pieces within the
// tolerance of each other), a stack of one open piece repeated in place, and open meshes; with
// the tolerance the engine takes (a quarter voxel) at coarse and fine grids.
TEST(JobMemoryTest, SeamEstimateBoundsWhatTheJoinHolds) {
  struct SeamCase {
    std::string name;
    Mesh mesh;
    bool made_of_open_pieces;
  };
  std::vector<SeamCase> cases;
  cases.push_back({"sparse soup", MakeSoup(20000, 0.01f, 1), true});
  cases.push_back({"crowded soup", MakeSoup(20000, 0.2f, 2), true});
  Mesh stack;
  for (uint32_t i = 0; i < 300; ++i)
    AppendMesh(stack, MakeBoxWithoutFace({0, 0, 1e-4 * i}, {1, 1, 1 + 1e-4 * i}, BoxFace::kMaxZ));
  cases.push_back({"stacked open boxes", std::move(stack), true});
  for (const char* file : {"test_nm.obj", "car.obj"}) {
    StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/" + file);
    ASSERT_TRUE(mesh.ok()) << file;
    cases.push_back({file, std::move(mesh).value(), false});
  }
  for (const SeamCase& c : cases) {
    const uint64_t counted = CountBoundaryEdges(c.mesh);
    for (uint32_t resolution : {16u, 64u, 256u}) {
      GridOptions grid_options;
      grid_options.resolution = resolution;
      StatusOr<Grid> grid = FitGrid(TriangleBounds(c.mesh), grid_options);
      ASSERT_TRUE(grid.ok());
      PrepOptions options;
      options.join_tolerance = VoxelizeOptions().join_tolerance_voxels * grid->voxel_size;
      const PreparedMesh prepared = PrepareMesh(c.mesh, options);
      const uint64_t edges = OddEdges(prepared.triangles, prepared.positions.size()).size();
      const uint64_t estimate =
          EstimateSeamBytes(counted, c.mesh.positions.size(), c.mesh.triangles.size());
      SCOPED_TRACE(std::string(c.name) + " at " + std::to_string(resolution) + ": " +
                   std::to_string(edges) + " boundary edges (counted " + std::to_string(counted) +
                   "), join held " + std::to_string(prepared.seam_bytes) + " B, estimated " +
                   std::to_string(estimate) + " B");
      EXPECT_EQ(edges, counted);
      EXPECT_LE(prepared.seam_bytes, estimate);
      if (c.made_of_open_pieces) {
        // The join ran, and the bound is not one that says nothing.
        EXPECT_GT(prepared.seam_bytes, 0u);
        EXPECT_LE(double(estimate), 4.0 * double(prepared.seam_bytes) + double(4 << 20));
      }
    }
  }
}

}  // namespace
}  // namespace voxel::gpu
