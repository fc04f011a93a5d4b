// The CPU backend's crossing sweep against the same backend driven pass by pass (the GL
// backend's path, with the volumes and gpu/vote.h): equal voxel for voxel on every method, vote,
// grouping, batching, mode and precision, on analytic shapes, the bundled meshes and, where the
// shared data set is present, every mesh in it; and the sweep's own ways of collecting and
// resolving its columns (in runs, the axes apart or together, columns on bit rows or sorted)
// equal to each other.
#include "gpu/cpu/crossing_sweep.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <gtest/gtest.h>

#include "gpu/cpu/column_raster.h"
#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/pass_plan.h"
#include "gpu/voxelizer.h"
#include "io/mesh_loading.h"
#include "tests/gpu/engine_test_util.h"
#include "tests/support/shapes.h"

namespace voxel::gpu {
namespace {

struct Variant {
  const char* name;
  VoxelizeOptions options;
};

std::vector<Variant> Variants() {
  std::vector<Variant> variants;
  auto add = [&](const char* name, auto edit) {
    VoxelizeOptions o;
    edit(o);
    variants.push_back({name, o});
  };
  add("grouped leak-aware", [](VoxelizeOptions&) {});
  add("grouped plain", [](VoxelizeOptions& o) { o.vote = Vote::kPlain; });
  add("grouped winding", [](VoxelizeOptions& o) { o.vote = Vote::kWinding; });
  add("components", [](VoxelizeOptions& o) { o.grouping = Grouping::kComponents; });
  add("no batching", [](VoxelizeOptions& o) { o.batching = false; });
  add("traditional", [](VoxelizeOptions& o) { o.method = Method::kTraditional; });
  add("traditional plain", [](VoxelizeOptions& o) {
    o.method = Method::kTraditional;
    o.vote = Vote::kPlain;
  });
  add("x", [](VoxelizeOptions& o) { o.method = Method::kAxisX; });
  add("y", [](VoxelizeOptions& o) { o.method = Method::kAxisY; });
  add("z", [](VoxelizeOptions& o) { o.method = Method::kAxisZ; });
  add("solid+surface", [](VoxelizeOptions& o) { o.mode = Mode::kSolidAndSurface; });
  return variants;
}

// run_crossings: SweepInput's; a few hundred makes even a small grid a sweep of many runs.
BitVolume RunJob(const Mesh& mesh, const Grid& grid, const VoxelizeOptions& options, bool sweep,
              CpuPrecision precision, VoxelizeStats* stats = nullptr,
              uint64_t run_crossings = SweepInput().run_crossings,
              SweepInput::Together together = SweepInput::Together::kAuto,
              SweepInput::ColumnRows rows = SweepInput::ColumnRows::kAuto,
              CpuSliceBackend::Early early = CpuSliceBackend::Early::kAuto, bool* took_early = nullptr) {
  auto owned = std::make_unique<CpuSliceBackend>(2, precision);
  CpuSliceBackend* backend = owned.get();
  backend->set_sweep(sweep);
  backend->set_run_crossings(run_crossings);
  backend->set_together(together);
  backend->set_column_rows(rows);
  backend->set_early_crossings(early);
  Voxelizer voxelizer(std::move(owned));
  StatusOr<VoxelizeResult> result = voxelizer.Voxelize(mesh, grid, options, CancelToken());
  EXPECT_TRUE(result.ok()) << result.status().ToString();
  if (!result.ok()) return BitVolume(grid.dims);
  if (stats) *stats = result->stats;
  if (took_early) *took_early = backend->last_sweep_early();
  return std::move(result).value().volume;
}

// The sweep with its crossings collected while the mesh is prepared (forced on any mesh) and
// after it: the same voxels. Returns whether the first took the early crossings.
bool ExpectSameEarlyAndLate(const std::string& name, const Mesh& mesh, const Grid& grid,
                            const VoxelizeOptions& options, CpuPrecision precision) {
  bool took_early = false;
  const BitVolume early = RunJob(mesh, grid, options, true, precision, nullptr,
                                 SweepInput().run_crossings, SweepInput::Together::kAuto,
                                 SweepInput::ColumnRows::kAuto, CpuSliceBackend::Early::kAlways,
                                 &took_early);
  const BitVolume late = RunJob(mesh, grid, options, true, precision, nullptr,
                                SweepInput().run_crossings, SweepInput::Together::kAuto,
                                SweepInput::ColumnRows::kAuto, CpuSliceBackend::Early::kNever);
  EXPECT_EQ(early, late) << name << ", crossings collected while the mesh is prepared";
  return took_early;
}

// Returns the number of variants compared.
int ExpectSameVoxels(const std::string& name, const Mesh& mesh, const Grid& grid) {
  int compared = 0;
  for (const Variant& v : Variants())
    for (CpuPrecision precision : {CpuPrecision::kExact, CpuPrecision::kGlCompatible}) {
      const BitVolume by_pass = RunJob(mesh, grid, v.options, false, precision);
      VoxelizeStats stats;
      const BitVolume swept = RunJob(mesh, grid, v.options, true, precision, &stats);
      uint64_t differing = 0;
      for (size_t i = 0; i < by_pass.word_count(); ++i)
        differing += std::popcount(by_pass.data()[i] ^ swept.data()[i]);
      EXPECT_EQ(differing, 0u) << name << ", " << v.name << ", precision " << int(precision) << ": "
                               << by_pass.Count() << " solid pass by pass, " << swept.Count()
                               << " swept";
      EXPECT_EQ(stats.solid_voxels, by_pass.Count());
      ExpectSameEarlyAndLate(name + ", " + v.name, mesh, grid, v.options, precision);
      if (precision == CpuPrecision::kExact) {
        // Swept in runs of slabs (as huge grids are): the same voxels.
        const BitVolume in_runs = RunJob(mesh, grid, v.options, true, precision, nullptr, 300);
        EXPECT_EQ(in_runs, swept) << name << ", " << v.name << ", in runs of slabs";
        // The axes apart on one run, and together on a budget they pass (they give up Y and Z
        // part way and go on in runs).
        EXPECT_EQ(RunJob(mesh, grid, v.options, true, precision, nullptr, SweepInput().run_crossings,
                         SweepInput::Together::kNever),
                  swept)
            << name << ", " << v.name << ", the axes apart";
        EXPECT_EQ(RunJob(mesh, grid, v.options, true, precision, nullptr, 300,
                         SweepInput::Together::kAlways),
                  swept)
            << name << ", " << v.name << ", together past the budget";
        // Every column of several passes resolved on bit rows, and every one sorted.
        for (const auto rows : {SweepInput::ColumnRows::kAlways, SweepInput::ColumnRows::kNever})
          EXPECT_EQ(RunJob(mesh, grid, v.options, true, precision, nullptr,
                           SweepInput().run_crossings, SweepInput::Together::kAuto, rows),
                    swept)
              << name << ", " << v.name << ", columns on rows: " << (rows == SweepInput::ColumnRows::kAlways);
      }
      ++compared;
    }
  return compared;
}

Grid UnitGrid(glm::uvec3 dims) {
  Grid grid;
  grid.dims = dims;
  grid.voxel_size = 1.0;
  return grid;
}

TEST(CrossingSweepTest, AnalyticShapesAreTheSameAsPassByPass) {
  // Nested, overlapping and open parts, faces on voxel centers, a grid cutting the shapes.
  Mesh scene = MakeBox({2.5, 2.5, 2.5}, {10.5, 10.5, 10.5});
  AppendMesh(scene, MakeIcosphere({6.2, 6.1, 5.9}, 2.3, 3));
  AppendMesh(scene, MakeTorus({14.0, 9.0, 8.0}, 4.0, 1.3, 24, 12));
  AppendMesh(scene, MakeBoxWithoutFace({3.2, 12.4, 1.7}, {9.9, 18.3, 7.1}, BoxFace::kMaxZ));
  AppendMesh(scene, MakeUvSphere({17.0, 17.0, 4.0}, 3.0, 16, 8));
  ExpectSameVoxels("scene 24^3", scene, UnitGrid({24, 21, 19}));
  ExpectSameVoxels("scene cut", scene, UnitGrid({13, 70, 9}));
}

// More passes cross one column than a byte can count: 300 open quads stacked along z, each its
// own group and pass, plus closed boxes nested around them (one pass each too).
TEST(CrossingSweepTest, HundredsOfPassesInOneColumn) {
  Mesh scene;
  for (int i = 0; i < 300; ++i) {
    const double z = 2.3 + i;
    const uint32_t base = uint32_t(scene.positions.size());
    for (const glm::dvec2 c : {glm::dvec2(1.2, 1.4), glm::dvec2(6.7, 1.1), glm::dvec2(6.9, 6.6),
                               glm::dvec2(1.1, 6.8)})
      scene.positions.push_back(glm::vec3(c.x, c.y + 0.01 * (i % 7), z));
    scene.triangles.push_back({base, base + 1, base + 2});
    scene.triangles.push_back({base, base + 2, base + 3});
  }
  for (int i = 0; i < 3; ++i)
    AppendMesh(scene, MakeBox({0.6 - 0.1 * i, 0.6 - 0.1 * i, 1.1 + i}, {7.4 + 0.1 * i, 7.4 + 0.1 * i, 303.7 - i}));
  ExpectSameVoxels("300 stacked quads", scene, UnitGrid({8, 8, 306}));
}

TEST(CrossingSweepTest, BundledMeshesAreTheSameAsPassByPass) {
  for (const char* file : {"bunny.obj", "teapot.obj", "spider.obj", "car.obj", "test_nm.obj"}) {
    StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/" + file);
    ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
    for (uint32_t resolution : {37u, 96u})
      ExpectSameVoxels(std::string(file) + " at " + std::to_string(resolution), *mesh,
                       testing::FitOrDie(*mesh, resolution));
  }
}

// The three axes are collected in one pass when a sample says their Y and Z crossings fit one
// run; forced past a small budget, the pass gives them up and the job goes on in runs. The same
// voxels every way.
TEST(CrossingSweepTest, TheAxesTogetherFallBackToRunsPastTheBudget) {
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/bunny.obj");
  ASSERT_TRUE(mesh.ok());
  const Grid grid = testing::FitOrDie(*mesh, 96);
  auto run = [&](uint64_t run_crossings, SweepInput::Together together, std::pair<bool, bool>* how) {
    auto backend = std::make_unique<CpuSliceBackend>(2);
    CpuSliceBackend* cpu = backend.get();
    backend->set_run_crossings(run_crossings);
    backend->set_together(together);
    Voxelizer voxelizer(std::move(backend));
    StatusOr<VoxelizeResult> result = voxelizer.Voxelize(*mesh, grid, VoxelizeOptions(), CancelToken());
    EXPECT_TRUE(result.ok()) << result.status().ToString();
    *how = cpu->last_sweep_together();
    return result.ok() ? std::move(result).value().volume : BitVolume(grid.dims);
  };
  const uint64_t fits = SweepInput().run_crossings;
  std::pair<bool, bool> how;
  const BitVolume apart = run(fits, SweepInput::Together::kNever, &how);
  EXPECT_EQ(how, std::make_pair(false, false));
  EXPECT_GT(apart.Count(), 0u);
  EXPECT_EQ(run(fits, SweepInput::Together::kAuto, &how), apart);
  EXPECT_EQ(how, std::make_pair(true, false)) << "fits one run: together";
  EXPECT_EQ(run(500, SweepInput::Together::kAuto, &how), apart);
  EXPECT_FALSE(how.first) << "the sample says 500 crossings do not hold them: apart";
  EXPECT_EQ(run(500, SweepInput::Together::kAlways, &how), apart);
  EXPECT_EQ(how, std::make_pair(true, true)) << "forced together past the budget: dropped";
}

// ../shared/data/meshes beside the checkout (CI has it; a user's machine may not).
// Three exactly collinear corners (a triangle the preparation drops) that still cover a column
// center of some axis once snapped to `subpixel_bits`: found by trying offsets.
bool FindCoveringSliver(int subpixel_bits, glm::vec3 (&corners)[3]) {
  // In the plane z = 5.25, along y = 3.5 + (x - 4.5) dy / 2 + offset: through the center
  // (4.5, 3.5) give or take a subpixel. The middle corner's y is half a subpixel off the grid
  // the other two share, so snapping bends the line there, around that center. The steps are
  // powers of two, so the corners' sums are exact and the corners collinear.
  const float subpixel = std::ldexp(1.0f, -subpixel_bits);
  for (int m = 1; m <= 4; ++m)
    for (int step = -64; step <= 64; ++step)
      for (const bool flip : {false, true}) {
      const float dy = float(m) * 0x1p-11f + subpixel / 2.0f;
      const float y = 3.5f - 0.75f * dy + float(step) * subpixel / 64.0f;
        corners[0] = {3.0f, y, 5.25f};
        corners[flip ? 2 : 1] = {5.0f, y + dy, 5.25f};
        corners[flip ? 1 : 2] = {7.0f, y + 2.0f * dy, 5.25f};
        const glm::dvec3 p[3] = {corners[0], corners[1], corners[2]};
        if (glm::cross(p[1] - p[0], p[2] - p[0]) != glm::dvec3(0.0)) continue;
        bool covers = false;
        RasterizeColumns(2, p, subpixel_bits, 24, 24,
                         [&](const ColumnHit&, bool covered) { covers |= covered; });
        if (covers) return true;
      }
  return false;
}

// The crossings collected from the input mesh while it is prepared name input triangles: those
// the preparation drops (repeated or collinear corners, an index out of range, a corner not
// finite) must not count, and a position no kept triangle uses may widen the input's window
// past the prepared mesh's, where the early crossings are of another grid and must not be used.
TEST(CrossingSweepTest, EarlyCrossingsDropWhatThePreparationDrops) {
  Mesh scene = MakeBox({2.5, 2.5, 2.5}, {10.5, 10.5, 10.5});
  AppendMesh(scene, MakeBoxWithoutFace({3.2, 12.4, 1.7}, {9.9, 18.3, 7.1}, BoxFace::kMaxZ));
  AppendMesh(scene, MakeUvSphere({17.0, 17.0, 4.0}, 3.0, 16, 8));
  const uint32_t base = uint32_t(scene.positions.size());
  // A collinear triangle inside the box (snapping can give it area), one with two corners at
  // one position, one with an index out of range, one with a corner not finite.
  scene.positions.push_back({3.0f, 3.0f, 3.0f});
  scene.positions.push_back({5.0f, 4.0f, 3.5f});
  scene.positions.push_back({7.0f, 5.0f, 4.0f});
  scene.positions.push_back({5.0f, 4.0f, 3.5f});
  scene.positions.push_back({std::nanf(""), 3.0f, 3.0f});
  scene.triangles.push_back({base, base + 1, base + 2});
  scene.triangles.push_back({base + 1, base + 3, base + 2});
  scene.triangles.push_back({base, base + 1, base + 99});
  scene.triangles.push_back({base, base + 4, base + 2});
  const Grid grid = UnitGrid({24, 21, 19});
  for (CpuPrecision precision : {CpuPrecision::kExact, CpuPrecision::kGlCompatible}) {
    // And a collinear triangle that covers a column once snapped (GL's 1/256 subpixels; at
    // 1/65536 none of these does): its crossings must go.
    if (precision == CpuPrecision::kGlCompatible) {
      Mesh with_sliver = scene;
      glm::vec3 sliver[3];
      ASSERT_TRUE(FindCoveringSliver(kGlSubpixelBits, sliver));
      const uint32_t at = uint32_t(with_sliver.positions.size());
      for (const glm::vec3& p : sliver) with_sliver.positions.push_back(p);
      with_sliver.triangles.push_back({at, at + 1, at + 2});
      for (const Variant& v : Variants()) {
        if (v.options.mode != Mode::kSolid) continue;
        const bool took_early = ExpectSameEarlyAndLate(std::string("a covering sliver, ") + v.name,
                                                       with_sliver, grid, v.options, precision);
        const bool three_axes = v.options.method == Method::kGrouped || v.options.method == Method::kTraditional;
        EXPECT_EQ(took_early, three_axes && v.options.vote != Vote::kWinding) << v.name;
      }
    }
    for (const Variant& v : Variants()) {
      if (v.options.mode != Mode::kSolid) continue;
      ExpectSameEarlyAndLate(std::string("dropped triangles, ") + v.name, scene, grid, v.options,
                             precision);
    }
    VoxelizeOptions options;
    EXPECT_TRUE(ExpectSameEarlyAndLate("dropped triangles", scene, grid, options, precision))
        << "the early crossings were used";
    // A position no triangle uses, beyond the kept triangles' window.
    Mesh wider = scene;
    wider.positions.push_back({40.0f, 30.0f, 30.0f});
    EXPECT_FALSE(ExpectSameEarlyAndLate("a wider input window", wider, UnitGrid({48, 40, 40}),
                                        options, precision))
        << "crossings of another window were used";
  }
}

TEST(CrossingSweepTest, SharedMeshesAreTheSameAsPassByPass) {
  const std::filesystem::path shared =
      std::filesystem::path(VOXEL_SOURCE_DIR).parent_path() / "shared" / "data" / "meshes";
  if (!std::filesystem::is_directory(shared)) GTEST_SKIP() << "no " << shared;
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(shared))
    if (entry.path().extension() == ".obj") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    StatusOr<Mesh> mesh = io::LoadMesh(file.string());
    ASSERT_TRUE(mesh.ok()) << file << ": " << mesh.status().ToString();
    ExpectSameVoxels(file.filename().string() + " at 48", *mesh, testing::FitOrDie(*mesh, 48));
  }
}

// A cubic or padded grid is voxelized on the mesh's window only: inside the mesh's box the
// voxels are those of the whole grid's job (what a cubic binvox held before), and for the
// default method everywhere.
TEST(CrossingSweepTest, CroppedToTheMeshEqualsTheWholeGridInsideTheMeshBox) {
  for (const char* file : {"bunny.obj", "teapot.obj", "spider.obj", "test_nm.obj"}) {
    StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/" + file);
    ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
    for (const bool cubic : {true, false}) {
      GridOptions grid_options;
      grid_options.resolution = 61;
      grid_options.cubic = cubic;
      grid_options.padding = cubic ? 0 : 5;
      StatusOr<Grid> grid = FitGrid(TriangleBounds(*mesh), grid_options);
      ASSERT_TRUE(grid.ok());
      const VoxelBox box = VoxelBoxOf(TriangleBounds(*mesh), *grid);
      for (const Variant& v : Variants()) {
        VoxelizeOptions whole = v.options;
        whole.crop_to_mesh = false;
        const BitVolume cropped = RunJob(*mesh, *grid, v.options, true, CpuPrecision::kExact);
        const BitVolume reference = RunJob(*mesh, *grid, whole, true, CpuPrecision::kExact);
        uint64_t inside_differs = 0, outside_solid = 0;
        for (uint32_t x = 0; x < grid->dims.x; ++x)
          for (uint32_t z = 0; z < grid->dims.z; ++z)
            for (uint32_t y = 0; y < grid->dims.y; ++y) {
              const bool in_box = x >= box.lo.x && x < box.hi.x && y >= box.lo.y && y < box.hi.y &&
                                  z >= box.lo.z && z < box.hi.z;
              if (in_box) inside_differs += cropped.Get(x, y, z) != reference.Get(x, y, z);
              else outside_solid += cropped.Get(x, y, z) && !reference.Get(x, y, z);
            }
        if (v.options.vote == Vote::kWinding) {
          // The cropped job's grid units are the whole grid's less the offset, rounded: its
          // winding numbers differ in the last bits, which can tip a voxel whose w is within
          // rounding of 1/2 (one voxel of test_nm's ~200k seen).
          const uint64_t box_voxels = uint64_t(box.hi.x - box.lo.x) * (box.hi.y - box.lo.y) * (box.hi.z - box.lo.z);
          EXPECT_LE(inside_differs, box_voxels / 10000) << file << (cubic ? " cubic, " : " padded, ") << v.name;
        } else {
          EXPECT_EQ(inside_differs, 0u) << file << (cubic ? " cubic, " : " padded, ") << v.name;
        }
        EXPECT_EQ(outside_solid, 0u) << "cropping only ever empties voxels: " << file << ", " << v.name;
        if (v.options.method == Method::kGrouped && v.options.vote == Vote::kLeakAware) {
          EXPECT_EQ(cropped, reference) << file << ", " << v.name;
        }
      }
    }
  }
}

// VoxelizeSlabs hands on the same volume as Voxelize, slab by slab in order: streamed from the
// sweep for solid jobs, from the made volume otherwise (surface modes, the pass-by-pass path).
TEST(CrossingSweepTest, SlabsInOrderAreTheVolume) {
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/spider.obj");
  ASSERT_TRUE(mesh.ok());
  GridOptions grid_options;
  grid_options.resolution = 45;
  grid_options.cubic = true;  // a window inside the grid: empty slabs before and after it
  StatusOr<Grid> grid = FitGrid(TriangleBounds(*mesh), grid_options);
  ASSERT_TRUE(grid.ok());
  // Sweep, sweep in runs of slabs, pass by pass, sweep together past the budget.
  for (const int path : {0, 1, 2, 3})
    for (const Variant& v : Variants()) {
      const bool sweep = path != 2;
      auto backend = std::make_unique<CpuSliceBackend>(2);
      backend->set_sweep(sweep);
      if (path == 1 || path == 3) backend->set_run_crossings(200);
      if (path == 3) backend->set_together(SweepInput::Together::kAlways);
      Voxelizer voxelizer(std::move(backend));
      StatusOr<VoxelizeResult> whole = voxelizer.Voxelize(*mesh, *grid, v.options, CancelToken());
      ASSERT_TRUE(whole.ok());
      BitVolume assembled(grid->dims);
      uint32_t next = 0;
      StatusOr<VoxelizeStats> stats = voxelizer.VoxelizeSlabs(
          *mesh, *grid, v.options, CancelToken(), [&](uint32_t x, const BitVolume& slab) {
            EXPECT_EQ(x, next++) << "in order";
            EXPECT_EQ(slab.dims(), glm::uvec3(1, grid->dims.y, grid->dims.z));
            assembled.OrAt(slab, glm::uvec3(x, 0, 0));
            return Status::Ok();
          });
      ASSERT_TRUE(stats.ok()) << stats.status().ToString();
      EXPECT_EQ(next, grid->dims.x);
      EXPECT_EQ(assembled, whole->volume) << v.name << ", path " << path;
      EXPECT_EQ(stats->solid_voxels, whole->volume.Count());
    }
}

// A range of x slabs (a part of a split job) is those slabs of the whole job, on every path
// (sweep, sweep in runs, pass by pass, together past the budget) and variant; ranges start before, in and after the
// mesh's window of a padded grid.
TEST(CrossingSweepTest, ARangeOfSlabsIsThoseSlabsOfTheWholeJob) {
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/test_nm.obj");
  ASSERT_TRUE(mesh.ok());
  GridOptions grid_options;
  grid_options.resolution = 41;
  grid_options.padding = 5;
  StatusOr<Grid> grid = FitGrid(TriangleBounds(*mesh), grid_options);
  ASSERT_TRUE(grid.ok());
  const uint32_t nx = grid->dims.x;
  const VoxelBox box = VoxelBoxOf(TriangleBounds(*mesh), *grid);
  ASSERT_GT(box.lo.x, 2u) << "the ranges below need empty slabs before the mesh";
  const std::pair<uint32_t, uint32_t> ranges[] = {
      {0, nx}, {0, 1}, {box.lo.x + 3, box.lo.x + 11}, {nx / 2, nx}, {nx - 1, nx}, {1, box.lo.x}};
  for (const int path : {0, 1, 2, 3})  // as SlabsInOrderAreTheVolume
    for (const Variant& v : Variants()) {
      auto make = [&] {
        auto backend = std::make_unique<CpuSliceBackend>(2);
        backend->set_sweep(path != 2);
        if (path == 1 || path == 3) backend->set_run_crossings(200);
        if (path == 3) backend->set_together(SweepInput::Together::kAlways);
        return std::make_unique<Voxelizer>(std::move(backend));
      };
      StatusOr<VoxelizeResult> whole = make()->Voxelize(*mesh, *grid, v.options, CancelToken());
      ASSERT_TRUE(whole.ok());
      for (const auto& [begin, end] : ranges) {
        VoxelizeOptions options = v.options;
        options.x_begin = begin;
        options.x_end = end;
        std::unique_ptr<Voxelizer> voxelizer = make();
        uint32_t next = begin;
        uint64_t solid = 0;
        StatusOr<VoxelizeStats> stats = voxelizer->VoxelizeSlabs(
            *mesh, *grid, options, CancelToken(), [&](uint32_t x, const BitVolume& slab) {
              EXPECT_EQ(x, next++) << "in order from the range's start";
              for (uint32_t z = 0; z < grid->dims.z; ++z)
                for (uint32_t y = 0; y < grid->dims.y; ++y) {
                  EXPECT_EQ(slab.Get(0, y, z), whole->volume.Get(x, y, z))
                      << v.name << ", path " << path << ", slab " << x;
                  solid += slab.Get(0, y, z);
                }
              return Status::Ok();
            });
        ASSERT_TRUE(stats.ok()) << stats.status().ToString();
        EXPECT_EQ(next, end) << "every slab of [" << begin << ", " << end << ")";
        EXPECT_EQ(stats->solid_voxels, solid);
        StatusOr<VoxelizeResult> ranged = voxelizer->Voxelize(*mesh, *grid, options, CancelToken());
        ASSERT_TRUE(ranged.ok());
        BitVolume expected = whole->volume;
        for (uint32_t x = 0; x < nx; ++x)
          if (x < begin || x >= end)
            for (uint32_t z = 0; z < grid->dims.z; ++z)
              for (uint32_t y = 0; y < grid->dims.y; ++y) expected.Set(x, y, z, false);
        EXPECT_EQ(ranged->volume, expected) << v.name << ", path " << path << ", [" << begin
                                            << ", " << end << ")";
      }
    }
}

TEST(CrossingSweepTest, AnEmptyRangeIsRefused) {
  const Mesh sphere = MakeIcosphere({0, 0, 0}, 1.0, 2);
  const Grid grid = testing::FitOrDie(sphere, 20);
  Voxelizer voxelizer(std::make_unique<CpuSliceBackend>(1));
  const uint32_t nx = grid.dims.x;
  for (const auto& [begin, end] : {std::pair{5u, 5u}, std::pair{7u, 3u}, std::pair{nx, nx + 10}}) {
    VoxelizeOptions options;
    options.x_begin = begin;
    options.x_end = end;
    StatusOr<VoxelizeResult> result = voxelizer.Voxelize(sphere, grid, options, CancelToken());
    ASSERT_FALSE(result.ok()) << "[" << begin << ", " << end << ")";
    EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument) << result.status().ToString();
  }
}

// What an engine keeps between jobs is bounded by TrimKept (a server counts it in its budget),
// on the sweep and on the pass-by-pass path, and trimming changes no voxel of the next job.
TEST(CrossingSweepTest, TrimKeptBoundsWhatTheEngineKeepsBetweenJobs) {
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/spider.obj");
  ASSERT_TRUE(mesh.ok());
  const Grid grid = testing::FitOrDie(*mesh, 160);
  for (const bool sweep : {true, false}) {
    auto backend = std::make_unique<CpuSliceBackend>(2);
    backend->set_sweep(sweep);
    Voxelizer voxelizer(std::move(backend));
    StatusOr<VoxelizeResult> first = voxelizer.Voxelize(*mesh, grid, VoxelizeOptions(), CancelToken());
    ASSERT_TRUE(first.ok());
    const uint64_t kept = voxelizer.KeptBytes();
    // (The sweep's Y crossings reuse the X crossings' buffer, so it keeps about 0.9 MiB here.)
    EXPECT_GT(kept, uint64_t(1) << 19) << (sweep ? "sweep" : "pass by pass") << ": warm buffers";
    voxelizer.TrimKept(kept);
    EXPECT_EQ(voxelizer.KeptBytes(), kept) << "within the bound: kept";
    voxelizer.TrimKept(kept / 3);
    EXPECT_LE(voxelizer.KeptBytes(), kept / 3);
    StatusOr<VoxelizeResult> second = voxelizer.Voxelize(*mesh, grid, VoxelizeOptions(), CancelToken());
    ASSERT_TRUE(second.ok());
    EXPECT_EQ(second->volume, first->volume);
    voxelizer.TrimKept(0);
    EXPECT_EQ(voxelizer.KeptBytes(), 0u);
  }
}

TEST(CrossingSweepTest, ASlabSinkErrorStopsTheJob) {
  const Mesh sphere = MakeIcosphere({0, 0, 0}, 1.0, 3);
  Voxelizer voxelizer(std::make_unique<CpuSliceBackend>(2));
  int calls = 0;
  StatusOr<VoxelizeStats> stats = voxelizer.VoxelizeSlabs(
      sphere, testing::FitOrDie(sphere, 40), VoxelizeOptions(), CancelToken(),
      [&](uint32_t x, const BitVolume&) { return ++calls, x == 7 ? Internal("disk full") : Status::Ok(); });
  ASSERT_FALSE(stats.ok());
  EXPECT_EQ(stats.status().message(), "disk full");
  EXPECT_EQ(calls, 8) << "no slab after the failing one";
}

// Long stages look at the token as they go, not only between stages: a surface job of seconds
// past its deadline ends within a fraction of a second.
TEST(CrossingSweepTest, ADeadlineStopsASurfaceJobWithinItsStage) {
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/teapot.obj");
  ASSERT_TRUE(mesh.ok());
  const Grid grid = testing::FitOrDie(*mesh, 900);
  Voxelizer voxelizer(std::make_unique<CpuSliceBackend>(2));
  VoxelizeOptions options;
  options.mode = Mode::kSolidAndSurface;
  const auto start = std::chrono::steady_clock::now();
  const CancelToken token(start + std::chrono::milliseconds(300));
  StatusOr<VoxelizeResult> result = voxelizer.Voxelize(*mesh, grid, options, token);
  const auto late = std::chrono::steady_clock::now() - (start + std::chrono::milliseconds(300));
  ASSERT_FALSE(result.ok()) << "the job finished within its deadline: make it bigger";
  EXPECT_EQ(result.status().code(), StatusCode::kDeadlineExceeded) << result.status().ToString();
  EXPECT_LT(late, std::chrono::milliseconds(1500)) << "the deadline was seen late";
}

// The backend forgets the job's mesh and plan when the job ends (they died with it): a render
// call after it is refused, not a read of freed memory.
TEST(CrossingSweepTest, TheBackendForgetsTheJobWhenItEnds) {
  const Mesh sphere = MakeIcosphere({0, 0, 0}, 1.0, 2);
  Voxelizer voxelizer(std::make_unique<CpuSliceBackend>(1));
  ASSERT_TRUE(voxelizer.Voxelize(sphere, testing::FitOrDie(sphere, 16), VoxelizeOptions(), CancelToken()).ok());
  BitVolume surface(glm::uvec3(16));
  EXPECT_EQ(voxelizer.backend().RenderSurface(&surface, CancelToken()).code(),
            StatusCode::kFailedPrecondition);
  std::array<uint32_t, 3> draws{};
  std::map<std::string, double> stage_ms;
  WindingCounts winding;
  EXPECT_EQ(voxelizer.backend()
                .RenderSolid({true, true, true}, SolidVote::kLeakAware,
                             [](uint32_t, uint32_t, const uint64_t*) {}, false, 0, 16, &draws,
                             &stage_ms, &winding, CancelToken())
                .code(),
            StatusCode::kFailedPrecondition);
}

TEST(CrossingSweepTest, CancelledJobStops) {
  const Mesh sphere = MakeIcosphere({0, 0, 0}, 1.0, 4);
  auto backend = std::make_unique<CpuSliceBackend>(1);
  Voxelizer voxelizer(std::move(backend));
  CancelToken token;
  token.Cancel();
  StatusOr<VoxelizeResult> result =
      voxelizer.Voxelize(sphere, testing::FitOrDie(sphere, 32), VoxelizeOptions(), token);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kCancelled);
}

}  // namespace
}  // namespace voxel::gpu
