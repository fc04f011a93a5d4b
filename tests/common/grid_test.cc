#include "common/grid.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace voxel {
namespace {

Box3 MakeBounds(glm::dvec3 min, glm::dvec3 max) {
  Box3 b;
  b.Extend(min);
  b.Extend(max);
  return b;
}

// The grid's box must contain `box`, and be centered on it.
void ExpectCoversCentered(const Grid& g, const Box3& box) {
  const glm::dvec3 end = g.origin + glm::dvec3(g.dims) * g.voxel_size;
  for (int a = 0; a < 3; ++a) {
    EXPECT_LE(g.origin[a], box.min[a] + 1e-9) << "axis " << a;
    EXPECT_GE(end[a], box.max[a] - 1e-9) << "axis " << a;
    EXPECT_NEAR(g.origin[a] + end[a], box.min[a] + box.max[a], 1e-9) << "axis " << a;
  }
}

// +-1e308 are finite, but their distance is not: no voxel size, no origin (it was accepted with
// voxel_size = inf and origin = -inf).
TEST(GridTest, BoundsTooFarApartForADoubleAreInvalid) {
  GridOptions options;
  options.resolution = 64;
  Box3 huge;
  huge.Extend(glm::dvec3(-1e308));
  huge.Extend(glm::dvec3(1e308));
  options.bounds = huge;
  StatusOr<Grid> grid = FitGrid(Box3(), options);
  ASSERT_FALSE(grid.ok());
  EXPECT_EQ(grid.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(grid.status().message().find("bounds: the box is too large"), std::string::npos)
      << grid.status().message();
  options.bounds.reset();
  StatusOr<Grid> from_mesh = FitGrid(huge, options);
  ASSERT_FALSE(from_mesh.ok());
  EXPECT_NE(from_mesh.status().message().find("mesh: the box is too large"), std::string::npos);
}

TEST(GridTest, LongestAxisGetsExactlyResolution) {
  const Box3 box = MakeBounds({0, 0, 0}, {10, 4.5, 3});
  GridOptions o;
  o.resolution = 10;
  StatusOr<Grid> g = FitGrid(box, o);
  ASSERT_TRUE(g.ok()) << g.status().ToString();
  EXPECT_EQ(g->dims, glm::uvec3(10, 5, 3));
  EXPECT_DOUBLE_EQ(g->voxel_size, 1.0);
  EXPECT_DOUBLE_EQ(g->origin.x, 0.0);
  EXPECT_DOUBLE_EQ(g->origin.y, -0.25);  // 5 voxels around 4.5, centered
  ExpectCoversCentered(*g, box);
}

TEST(GridTest, LongestAxisExactEvenWhenSizeOverVoxelRoundsBadly) {
  // 0.3 / (0.3 / 3) is not exactly 3 in floating point; the longest axis must still get 3.
  const Box3 box = MakeBounds({0.1, 0, 0}, {0.4, 0.1, 0.2});
  GridOptions o;
  o.resolution = 3;
  StatusOr<Grid> g = FitGrid(box, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->dims.x, 3u);
  ExpectCoversCentered(*g, box);
}

TEST(GridTest, ShorterAxesCoverTheBoxAndAreCentered) {
  const Box3 box = MakeBounds({-3, 1, 7}, {2, 1.3, 9.7});
  GridOptions o;
  o.resolution = 128;
  StatusOr<Grid> g = FitGrid(box, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->dims.x, 128u);
  const double h = 5.0 / 128;
  EXPECT_DOUBLE_EQ(g->voxel_size, h);
  EXPECT_EQ(g->dims.y, uint32_t(std::ceil(0.3 / h)));
  EXPECT_EQ(g->dims.z, uint32_t(std::ceil(2.7 / h)));
  ExpectCoversCentered(*g, box);
}

TEST(GridTest, FlatBoxGetsOneVoxelOnItsFlatAxis) {
  const Box3 box = MakeBounds({0, 0, 5}, {4, 2, 5});
  GridOptions o;
  o.resolution = 8;
  StatusOr<Grid> g = FitGrid(box, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->dims, glm::uvec3(8, 4, 1));
  EXPECT_DOUBLE_EQ(g->Center(0, 0, 0).z, 5.0);
}

TEST(GridTest, VoxelSizeModeUsesTheGivenSize) {
  const Box3 box = MakeBounds({0, 0, 0}, {1, 2, 3});
  GridOptions o;
  o.voxel_size = 0.25;
  o.resolution = 1;  // ignored
  StatusOr<Grid> g = FitGrid(box, o);
  ASSERT_TRUE(g.ok());
  EXPECT_DOUBLE_EQ(g->voxel_size, 0.25);
  EXPECT_EQ(g->dims, glm::uvec3(4, 8, 12));
  ExpectCoversCentered(*g, box);
  o.voxel_size = 0.4;
  g = FitGrid(box, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->dims, glm::uvec3(3, 5, 8));
  ExpectCoversCentered(*g, box);
}

TEST(GridTest, ExplicitBoundsReplaceTheMeshBox) {
  const Box3 mesh = MakeBounds({0, 0, 0}, {1, 1, 1});
  GridOptions o;
  o.resolution = 20;
  o.bounds = MakeBounds({-5, -5, -5}, {5, 5, 15});
  StatusOr<Grid> g = FitGrid(mesh, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->dims, glm::uvec3(10, 10, 20));
  EXPECT_EQ(g->origin, glm::dvec3(-5, -5, -5));
  // An empty mesh is fine when the box is given.
  EXPECT_TRUE(FitGrid(Box3{}, o).ok());
}

TEST(GridTest, PaddingAddsEmptyVoxelsOnEverySide) {
  const Box3 box = MakeBounds({0, 0, 0}, {8, 4, 2});
  GridOptions o;
  o.resolution = 8;
  o.padding = 2;
  StatusOr<Grid> g = FitGrid(box, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->dims, glm::uvec3(12, 8, 6));
  EXPECT_DOUBLE_EQ(g->voxel_size, 1.0);
  EXPECT_EQ(g->origin, glm::dvec3(-2, -2, -2));
}

TEST(GridTest, CubicMakesAllAxesEqualAndKeepsTheBoxCentered) {
  const Box3 box = MakeBounds({0, 0, 0}, {8, 4, 2});
  GridOptions o;
  o.resolution = 8;
  o.cubic = true;
  StatusOr<Grid> g = FitGrid(box, o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->dims, glm::uvec3(8, 8, 8));
  EXPECT_EQ(g->origin, glm::dvec3(0, -2, -3));
  ExpectCoversCentered(*g, box);
}

TEST(GridTest, CenterAndToGridAgree) {
  Grid g;
  g.dims = {4, 4, 4};
  g.origin = {1, 2, 3};
  g.voxel_size = 0.5;
  EXPECT_EQ(g.Center(0, 1, 3), glm::dvec3(1.25, 2.75, 4.75));
  EXPECT_EQ(g.ToGrid(g.Center(2, 0, 1)), glm::dvec3(2.5, 0.5, 1.5));
  EXPECT_EQ(g.VoxelCount(), 64u);
}

void ExpectInvalid(const Box3& box, const GridOptions& o, const char* what) {
  StatusOr<Grid> g = FitGrid(box, o);
  ASSERT_FALSE(g.ok()) << what;
  EXPECT_EQ(g.status().code(), StatusCode::kInvalidArgument) << what;
  EXPECT_FALSE(g.status().message().empty()) << what;
}

TEST(GridTest, RejectsZeroResolution) {
  GridOptions o;
  o.resolution = 0;
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), o, "resolution 0");
  StatusOr<Grid> g = FitGrid(MakeBounds({0, 0, 0}, {1, 1, 1}), o);
  EXPECT_NE(g.status().message().find("resolution"), std::string::npos);
}

TEST(GridTest, RejectsNegativeOrNonFiniteVoxelSize) {
  GridOptions o;
  o.voxel_size = -0.5;
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), o, "negative voxel_size");
  o.voxel_size = std::numeric_limits<double>::infinity();
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), o, "infinite voxel_size");
  o.voxel_size = std::numeric_limits<double>::quiet_NaN();
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), o, "NaN voxel_size");
}

TEST(GridTest, RejectsBoundsWithMinNotBelowMax) {
  GridOptions o;
  o.bounds = MakeBounds({0, 0, 0}, {1, 0, 1});  // zero extent in y
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), o, "flat bounds");
  Box3 inverted;
  inverted.min = {0, 0, 0};
  inverted.max = {-1, 1, 1};
  inverted.empty = false;
  o.bounds = inverted;
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), o, "inverted bounds");
}

TEST(GridTest, RejectsAxesOverMaxDim) {
  GridOptions o;
  o.resolution = 5000;
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), o, "resolution over max_dim");
  o.resolution = 100;
  o.max_dim = 100;
  EXPECT_TRUE(FitGrid(MakeBounds({0, 0, 0}, {1, 1, 1}), o).ok());
  o.padding = 1;
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), o, "padding pushes over max_dim");
  GridOptions v;
  v.voxel_size = 1e-4;
  ExpectInvalid(MakeBounds({0, 0, 0}, {1, 1, 1}), v, "voxel_size too fine");
}

TEST(GridTest, RejectsEmptyMeshAndCoincidentVertices) {
  GridOptions o;
  ExpectInvalid(Box3{}, o, "empty mesh");
  ExpectInvalid(MakeBounds({1, 1, 1}, {1, 1, 1}), o, "single point in resolution mode");
  o.voxel_size = 0.5;
  StatusOr<Grid> g = FitGrid(MakeBounds({1, 1, 1}, {1, 1, 1}), o);
  ASSERT_TRUE(g.ok());
  EXPECT_EQ(g->dims, glm::uvec3(1, 1, 1));
}

TEST(GridTest, TooManyVoxelsIsResourceExhausted) {
  GridOptions options;
  options.resolution = 2048;
  const StatusOr<Grid> g = FitGrid(MakeBounds({0, 0, 0}, {1, 1, 1}), options);
  EXPECT_EQ(g.status().code(), StatusCode::kResourceExhausted);
  options.max_voxels = uint64_t(1) << 34;
  EXPECT_TRUE(FitGrid(MakeBounds({0, 0, 0}, {1, 1, 1}), options).ok());
}

// Found by the request fuzzer: an axis needing ~1e161 voxels made the message's integer
// conversion undefined behaviour (UBSan). It must be a plain INVALID_ARGUMENT.
TEST(GridTest, AbsurdlyManyVoxelsOnAnAxisIsAnErrorNotAnOverflow) {
  Box3 box;
  box.Extend(glm::dvec3(-1.0));
  box.Extend(glm::dvec3(1.0));
  GridOptions options;
  options.voxel_size = 1e-160;
  StatusOr<Grid> grid = FitGrid(box, options);
  ASSERT_FALSE(grid.ok());
  EXPECT_EQ(grid.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(grid.status().message().find("axis x needs 2000000000"), std::string::npos)
      << grid.status().message();
}

}  // namespace
}  // namespace voxel
