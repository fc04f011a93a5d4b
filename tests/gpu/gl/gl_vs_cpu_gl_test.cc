// GL output equals the CPU reference voxel for voxel, except where the CPU finds a near-tie.
#include <cstdio>
#include <memory>

#include <gtest/gtest.h>

#include "io/mesh_loading.h"
#include "tests/support/shapes.h"
#include "gpu/gl/gl_slice_backend.h"
#include "tests/gpu/engine_test_util.h"
#include "tests/support/test_egl_device.h"

namespace voxel::gpu {
namespace {

using testing::Compare;
using testing::Difference;
using testing::FitOrDie;
using testing::RunCpu;

class GlVsCpuTest : public ::testing::Test {
 protected:
  void SetUp() override {
    StatusOr<std::unique_ptr<GlSliceBackend>> backend = GlSliceBackend::Create(TestEglDevice());
    if (!backend.ok()) {
      GTEST_SKIP() << "no EGL device: " << backend.status().ToString();
    }
    voxelizer_ = std::make_unique<Voxelizer>(std::move(backend).value());
  }

  BitVolume RunGl(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options) {
    StatusOr<VoxelizeResult> result = voxelizer_->Voxelize(mesh, grid, options, CancelToken());
    EXPECT_TRUE(result.ok()) << result.status().ToString();
    return result.ok() ? std::move(result).value().volume : BitVolume(grid.dims);
  }

  // Every method, and the surface modes, on the same mesh.
  void ExpectSame(const Mesh& mesh, const Grid& grid, const char* name) {
    struct Case {
      Method method;
      Mode mode;
    };
    for (Case c : {Case{Method::kAxisX, Mode::kSolid}, Case{Method::kAxisY, Mode::kSolid},
                   Case{Method::kAxisZ, Mode::kSolid}, Case{Method::kGrouped, Mode::kSolid},
                   Case{Method::kTraditional, Mode::kSolid}, Case{Method::kGrouped, Mode::kSurface},
                   Case{Method::kGrouped, Mode::kSolidAndSurface}}) {
      const Method method = c.method;
      VoxelizeOptions options;
      options.method = method;
      options.mode = c.mode;
      BitVolume ties(grid.dims);
      const BitVolume cpu = RunCpu(mesh, grid, options, &ties, nullptr, CpuPrecision::kGlCompatible);
      const BitVolume gl = RunGl(mesh, grid, options);
      const Difference d = Compare(cpu, gl, ties);
      EXPECT_EQ(d.outside_ties, 0u) << name << " method " << int(method) << " mode " << int(c.mode);
      std::printf("[ %s method %d mode %d ] solid %llu, tie voxels %llu, differing at ties %llu\n", name,
                  int(method), int(c.mode), (unsigned long long)cpu.Count(), (unsigned long long)ties.Count(),
                  (unsigned long long)d.at_ties);
    }
  }

  std::unique_ptr<Voxelizer> voxelizer_;
};

TEST_F(GlVsCpuTest, SphereMatchesCpu) {
  const Mesh sphere = MakeUvSphere({0.1, -0.2, 0.3}, 1.0, 48, 24);
  ExpectSame(sphere, FitOrDie(sphere, 64), "sphere");
}

TEST_F(GlVsCpuTest, TorusMatchesCpu) {
  const Mesh torus = MakeTorus({0, 0, 0}, 1.0, 0.35, 64, 24);
  ExpectSame(torus, FitOrDie(torus, 96), "torus");
}

Grid ExplicitGrid(glm::uvec3 dims, glm::dvec3 origin, double size) {
  Grid grid;
  grid.dims = dims;
  grid.origin = origin;
  grid.voxel_size = size;
  return grid;
}

TEST_F(GlVsCpuTest, CubeWithFacesOnVoxelCentersMatchesCpu) {
  const Mesh cube = MakeBox({2.5, 2.5, 2.5}, {10.5, 10.5, 10.5});
  ExpectSame(cube, ExplicitGrid({16, 16, 16}, {0, 0, 0}, 1.0), "cube on centers");
}

TEST_F(GlVsCpuTest, CubeWithFacesOnGridPlanesMatchesCpu) {
  const Mesh cube = MakeBox({2.0, 3.0, 1.0}, {11.0, 9.0, 14.0});
  ExpectSame(cube, ExplicitGrid({16, 16, 16}, {0, 0, 0}, 1.0), "cube on planes");
}

TEST_F(GlVsCpuTest, NonCubicGridMatchesCpu) {
  Mesh mesh = MakeTorus({0, 0, 0}, 1.0, 0.3, 48, 16);
  AppendMesh(mesh, MakeUvSphere({0.9, 0.2, 0.1}, 0.5, 32, 16));
  ExpectSame(mesh, ExplicitGrid({70, 41, 23}, {-1.4, -1.4, -0.35}, 2.8 / 70), "non-cubic");
}

TEST_F(GlVsCpuTest, AxisLongerThanOnePassMatchesCpu) {
  // 2048 slices along x need two 1024-bit ranges; y and z stay tiny.
  const Mesh rod = MakeUvSphere({0, 0, 0}, 1.0, 64, 32);
  Mesh stretched = rod;
  for (glm::vec3& p : stretched.positions) p.x *= 85.0f;
  ExpectSame(stretched, ExplicitGrid({2048, 24, 24}, {-85.2, -1.1, -1.1}, 170.4 / 2048), "2048x24x24");
}

TEST_F(GlVsCpuTest, AxisLongerThanOneTileMatchesCpu) {
  // 2100 columns along the tile's height for the Y and Z projections: two framebuffer tiles.
  Mesh rod = MakeUvSphere({0, 0, 0}, 1.0, 32, 16);
  for (glm::vec3& p : rod.positions) p.x *= 100.0f;
  ExpectSame(rod, ExplicitGrid({2100, 16, 16}, {-100.5, -1.1, -1.1}, 201.0 / 2100), "2100x16x16");
}

TEST_F(GlVsCpuTest, SixtyFourDisjointSpheresTakeOneDrawPerAxisOnGl) {
  Mesh mesh;
  for (int i = 0; i < 64; ++i)
    AppendMesh(mesh, MakeUvSphere({(i % 4) * 3.0, (i / 4 % 4) * 3.0, (i / 16) * 3.0}, 1.2, 16, 8));
  const Grid grid = FitOrDie(mesh, 64);
  VoxelizeOptions batched, unbatched;
  unbatched.batching = false;
  StatusOr<VoxelizeResult> a = voxelizer_->Voxelize(mesh, grid, batched, CancelToken());
  StatusOr<VoxelizeResult> b = voxelizer_->Voxelize(mesh, grid, unbatched, CancelToken());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->volume, b->volume);
  EXPECT_EQ(a->volume, RunCpu(mesh, grid, batched, nullptr, nullptr, CpuPrecision::kGlCompatible));
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_EQ(a->stats.passes[axis], 1u);
    EXPECT_EQ(b->stats.passes[axis], 64u);
  }
}

TEST_F(GlVsCpuTest, GridCuttingThroughTheMeshMatchesCpu) {
  // Explicit bounds over part of the mesh: triangles cross the framebuffer's edges and the
  // first and last slices, so GL clips them and parity starts mid-surface.
  Mesh mesh = MakeTorus({0, 0, 0}, 1.0, 0.4, 96, 32);
  AppendMesh(mesh, MakeUvSphere({0.3, 0.2, 0.1}, 0.8, 48, 24));
  ExpectSame(mesh, ExplicitGrid({40, 37, 20}, {-0.61, -1.05, -0.23}, 0.025), "cut grid");
}

class GlVsCpuRealMeshTest : public GlVsCpuTest, public ::testing::WithParamInterface<const char*> {};

TEST_P(GlVsCpuRealMeshTest, RealMeshMatchesCpu) {
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/" + GetParam());
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  ExpectSame(*mesh, FitOrDie(*mesh, 96), GetParam());
}

TEST_F(GlVsCpuTest, OpenMeshReachingTheLastVoxelCenterMatchesCpu) {
  // No padding: the mesh spans the grid, so crossings lie beyond the last voxel center and the
  // leak flag needs its own slice (one past the grid) instead of the last voxel's bit.
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/teapot.obj");
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  ExpectSame(*mesh, FitOrDie(*mesh, 64, 0), "teapot unpadded");
  ExpectSame(*mesh, FitOrDie(*mesh, 128, 0), "teapot unpadded 128");
}

INSTANTIATE_TEST_SUITE_P(Meshes, GlVsCpuRealMeshTest,
                         ::testing::Values("bunny.obj", "teapot.obj", "spider.obj", "car.obj",
                                           "test_nm.obj"));

}  // namespace
}  // namespace voxel::gpu
