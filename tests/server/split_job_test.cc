// x ranges of a job (VoxelizeOptions.x_begin/x_end) through real in-process servers, and the
// client library's VoxelizeSplit over two of them: the same slabs as the unsplit job, ranges
// validated before any work, a range that fails mid-stream retried to the same volume.
#include "client/lib/split_job.h"

#include <atomic>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "io/mesh_loading.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

// The slabs a streamed reply hands on, assembled, with the order checked.
struct Assembled {
  BitVolume volume;
  uint32_t next = 0;
  uint32_t starts = 0;
  v1::VolumeHeader header;
  client::SlabReceiver Receiver() {
    client::SlabReceiver r;
    r.start = [this](const Grid& grid, const v1::VolumeHeader& h) {
      ++starts;
      volume = BitVolume(grid.dims);
      header = h;
      next = h.x_begin();
      return Status::Ok();
    };
    r.slab = [this](uint32_t x, const BitVolume& slab) {
      EXPECT_EQ(x, next++) << "slabs in x order";
      volume.OrAt(slab, glm::uvec3(x, 0, 0));
      return Status::Ok();
    };
    return r;
  }
};

std::string BunnyDraco() {
  StatusOr<Mesh> mesh = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/bunny.obj");
  EXPECT_TRUE(mesh.ok());
  return mesh.ok() ? EncodeDraco(mesh.value()) : std::string();
}

// The CPU sweep, which fails UNAVAILABLE (a lost context) after handing on `rows` rows of its
// first job while `failures` lasts: the call has streamed slabs when it fails.
class FailsMidStreamBackend final : public gpu::SliceBackend {
 public:
  FailsMidStreamBackend(std::shared_ptr<std::atomic<int>> failures, uint32_t rows)
      : failures_(std::move(failures)), rows_(rows) {}
  std::string Name() const override { return "cpu failing mid-stream"; }
  Status Begin(const gpu::PreparedMesh& mesh, const Grid& grid, const gpu::PassPlan& plan) override {
    return inner_.Begin(mesh, grid, plan);
  }
  Status RenderPass(int axis, uint32_t pass, const gpu::PassOutput& out, uint32_t* draws,
                    const gpu::CancelToken& cancel) override {
    return inner_.RenderPass(axis, pass, out, draws, cancel);
  }
  bool RendersWholeSolid() const override { return true; }
  Status RenderSolid(const std::array<bool, 3>& axes, gpu::SolidVote vote, const gpu::SolidRowSink& rows,
                     bool ordered, uint32_t x_begin, uint32_t x_end, std::array<uint32_t, 3>* draws,
                     std::map<std::string, double>* stage_ms, gpu::WindingCounts* winding,
                     const gpu::CancelToken& cancel) override {
    const bool fail = failures_->fetch_sub(1) > 0;
    uint32_t passed = 0;
    const gpu::SolidRowSink some = [&](uint32_t x, uint32_t z, const uint64_t* bits) {
      if (!fail || passed++ < rows_) rows(x, z, bits);
    };
    RETURN_IF_ERROR(inner_.RenderSolid(axes, vote, some, ordered, x_begin, x_end, draws,
                                       stage_ms, winding, cancel));
    return fail ? Unavailable("injected: context lost mid-job") : Status::Ok();
  }
  Status RenderSurface(BitVolume* surface, const gpu::CancelToken& cancel) override {
    return inner_.RenderSurface(surface, cancel);
  }

 private:
  std::shared_ptr<std::atomic<int>> failures_;
  const uint32_t rows_;
  gpu::CpuSliceBackend inner_{1};
};

// One worker on FailsMidStreamBackend(failures, rows).
TestServer StartFailingServer(std::shared_ptr<std::atomic<int>> failures, uint32_t rows) {
  ServerHooks hooks;
  hooks.make_backend = [failures, rows]() -> StatusOr<std::unique_ptr<gpu::SliceBackend>> {
    return std::unique_ptr<gpu::SliceBackend>(std::make_unique<FailsMidStreamBackend>(failures, rows));
  };
  return StartServer(TestConfig(1), std::move(hooks));
}

TEST(SplitJobTest, ARangeReplyHoldsThoseSlabsOfTheWholeJob) {
  TestServer t = StartServer(TestConfig());
  const std::string draco = BunnyDraco();
  v1::VoxelizeOptions options = Resolution(53);
  Assembled whole;
  StatusOr<client::RemoteResult> all = t.client->VoxelizeStreamed(draco, options, whole.Receiver());
  ASSERT_TRUE(all.ok()) << all.status().ToString();
  EXPECT_EQ(whole.header.x_begin(), 0u);
  EXPECT_EQ(whole.header.x_end(), whole.volume.dims().x);
  const uint32_t nx = whole.volume.dims().x;

  options.set_x_begin(9);
  options.set_x_end(31);
  Assembled part;
  StatusOr<client::RemoteResult> some = t.client->VoxelizeStreamed(draco, options, part.Receiver());
  ASSERT_TRUE(some.ok()) << some.status().ToString();
  EXPECT_EQ(part.header.x_begin(), 9u);
  EXPECT_EQ(part.header.x_end(), 31u);
  EXPECT_EQ(part.next, 31u);
  uint64_t solid = 0;
  for (uint32_t x = 0; x < nx; ++x)
    for (uint32_t z = 0; z < whole.volume.dims().z; ++z)
      for (uint32_t y = 0; y < whole.volume.dims().y; ++y) {
        const bool in = x >= 9 && x < 31;
        ASSERT_EQ(part.volume.Get(x, y, z), in && whole.volume.Get(x, y, z)) << x << " " << y << " " << z;
        solid += in && whole.volume.Get(x, y, z);
      }
  EXPECT_EQ(some->summary.solid_voxels(), solid) << "the summary counts the range";
}

TEST(SplitJobTest, RangesOutsideTheGridAreRefusedBeforeAnyWork) {
  TestServer t = StartServer(TestConfig());
  const std::string draco = BunnyDraco();
  StatusOr<Grid> grid = client::FitGridForRequest(draco, Resolution(40));
  ASSERT_TRUE(grid.ok());
  const uint32_t nx = grid->dims.x;
  struct Case {
    uint32_t begin, end;
    const char* field;
  };
  for (const Case& c : {Case{5, 5, "options.x_end"}, Case{9, 2, "options.x_end"},
                        Case{0, nx + 1, "options.x_end"}, Case{nx, 0, "options.x_begin"},
                        Case{nx + 3, nx + 7, "options.x_end"}}) {
    v1::VoxelizeOptions options = Resolution(40);
    options.set_x_begin(c.begin);
    options.set_x_end(c.end);
    StatusOr<client::RemoteResult> result = t.client->Voxelize(draco, options, 20s * kSlowdown);
    ASSERT_FALSE(result.ok()) << c.begin << ", " << c.end;
    EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument) << result.status().ToString();
    EXPECT_NE(result.status().message().find(c.field), std::string::npos) << result.status().ToString();
  }
  EXPECT_EQ(t.Outcome("OK"), 0u);
}

// The client fits the grid the server fits, from the same bytes, for every way of giving it.
TEST(SplitJobTest, TheClientFitsTheServersGrid) {
  TestServer t = StartServer(TestConfig());
  const std::string draco = BunnyDraco();
  std::vector<v1::VoxelizeOptions> cases = {Resolution(37), Resolution(64)};
  cases[1].set_cubic(true);
  cases[1].set_padding(3);
  v1::VoxelizeOptions by_size;
  by_size.set_voxel_size(0.0071);
  cases.push_back(by_size);
  v1::VoxelizeOptions boxed = Resolution(20);
  boxed.mutable_bounds()->mutable_min()->set_x(-0.2);
  boxed.mutable_bounds()->mutable_min()->set_y(0.0);
  boxed.mutable_bounds()->mutable_min()->set_z(-0.1);
  boxed.mutable_bounds()->mutable_max()->set_x(0.1);
  boxed.mutable_bounds()->mutable_max()->set_y(0.2);
  boxed.mutable_bounds()->mutable_max()->set_z(0.1);
  cases.push_back(boxed);
  for (const v1::VoxelizeOptions& options : cases) {
    StatusOr<Grid> mine = client::FitGridForRequest(draco, options);
    ASSERT_TRUE(mine.ok()) << mine.status().ToString();
    StatusOr<client::RemoteResult> theirs = t.client->Voxelize(draco, options, 20s * kSlowdown);
    ASSERT_TRUE(theirs.ok()) << theirs.status().ToString();
    EXPECT_EQ(mine->dims, theirs->grid.dims);
    EXPECT_EQ(mine->origin, theirs->grid.origin);
    EXPECT_EQ(mine->voxel_size, theirs->grid.voxel_size);
  }
}

TEST(SplitJobTest, SplitOverTwoServersIsTheUnsplitVolume) {
  TestServer a = StartServer(TestConfig());
  TestServer b = StartServer(TestConfig());
  const std::string draco = BunnyDraco();
  for (uint32_t resolution : {64u, 75u}) {  // 75: nx is odd, the ranges are uneven
    const v1::VoxelizeOptions options = Resolution(resolution);
    Assembled whole;
    ASSERT_TRUE(a.client->VoxelizeStreamed(draco, options, whole.Receiver()).ok());
    for (uint32_t parts : {2u, 3u, 7u}) {
      Assembled split;
      client::SplitSettings settings;
      settings.parts = parts;
      client::SplitReport report;
      StatusOr<client::RemoteResult> result = client::VoxelizeSplit(
          {a.client.get(), b.client.get()}, draco, options, split.Receiver(), settings, &report);
      ASSERT_TRUE(result.ok()) << result.status().ToString();
      EXPECT_EQ(split.starts, 1u);
      EXPECT_EQ(split.next, whole.volume.dims().x) << "every slab once, in order";
      EXPECT_EQ(split.volume, whole.volume) << resolution << ", " << parts << " parts";
      EXPECT_EQ(result->summary.solid_voxels(), whole.volume.Count());
      EXPECT_EQ(result->header.x_end(), whole.volume.dims().x);
      EXPECT_EQ(report.parts, parts);
      EXPECT_EQ(report.retries, 0u);
    }
  }
}

// One server loses its context after streaming part of its range: the range is retried on
// the other server, the slabs already handed on are not repeated, and the volume is the same.
TEST(SplitJobTest, ARangeThatFailsMidStreamIsRetriedToTheSameVolume) {
  auto failures = std::make_shared<std::atomic<int>>(1);
  TestServer flaky = StartFailingServer(failures, 700);
  TestServer good = StartServer(TestConfig());
  const std::string draco = BunnyDraco();
  const v1::VoxelizeOptions options = Resolution(70);
  Assembled whole;
  ASSERT_TRUE(good.client->VoxelizeStreamed(draco, options, whole.Receiver()).ok());
  for (const bool flaky_first : {true, false}) {  // the failing range is the first, then the second
    failures->store(1);
    Assembled split;
    client::SplitSettings settings;
    client::SplitReport report;
    std::vector<const client::VoxelizerClient*> clients = {flaky.client.get(), good.client.get()};
    if (!flaky_first) std::swap(clients[0], clients[1]);
    StatusOr<client::RemoteResult> result =
        client::VoxelizeSplit(clients, draco, options, split.Receiver(), settings, &report);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    EXPECT_EQ(failures->load(), 0) << "the failure was injected";
    EXPECT_EQ(report.retries, 1u);
    EXPECT_EQ(split.volume, whole.volume);
    EXPECT_EQ(split.next, whole.volume.dims().x);
  }
}

TEST(SplitJobTest, ARangeThatFailsForGoodFailsTheSplit) {
  auto failures = std::make_shared<std::atomic<int>>(1000);
  TestServer flaky = StartFailingServer(failures, 10);
  Assembled split;
  client::SplitSettings settings;
  settings.retries = 1;
  StatusOr<client::RemoteResult> result = client::VoxelizeSplit(
      {flaky.client.get()}, BunnyDraco(), Resolution(40), split.Receiver(), settings);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kUnavailable) << result.status().ToString();
}

}  // namespace
}  // namespace voxel::server::testing
