#include "client/lib/voxelizer_client.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server.h>
#include <grpcpp/server_builder.h>
#include <grpcpp/support/channel_arguments.h>
#include <gtest/gtest.h>

#include "common/rle.h"

namespace voxel::client {
namespace {

namespace v1 = voxelizer::v1;
using std::chrono::milliseconds;

// How the fake server answers the next call.
enum class Reply {
  kGood,
  kError,             // INVALID_ARGUMENT with a message, after reading the upload
  kSlow,              // nothing until the call is cancelled
  kBadCrc,
  kBadCount,
  kOutOfOrder,        // the second slab range before the first
  kOverlap,           // a slab range that starts inside the previous one
  kGap,               // a slab range left out
  kTruncatedRuns,     // one message's run list misses its last run
  kRunsBeforeHeader,
  kNoSummary,
  kSecondHeader,
  kHugeHeader,        // a grid over the client's limits
};

struct Upload {
  v1::VoxelizeOptions options;
  std::vector<size_t> chunk_sizes;
  std::string bytes;
};

BitVolume Pattern(glm::uvec3 dims, uint32_t seed) {
  BitVolume v(dims);
  std::mt19937 rng(seed);
  std::bernoulli_distribution flip(0.05);
  bool on = false;
  for (uint32_t x = 0; x < dims.x; ++x)
    for (uint32_t z = 0; z < dims.z; ++z)
      for (uint32_t y = 0; y < dims.y; ++y) {
        if (flip(rng)) on = !on;
        if (on) v.Set(x, y, z);
      }
  return v;
}

constexpr uint32_t kSlabsPerMessage = 3;
constexpr char kErrorMessage[] = "options.resolution: 0 is not in 1..4096";

// A tiny in-process stand-in for the real service: reads and records the whole upload, then
// answers with `volume` (or a broken or failed reply, as set by `reply`).
class FakeVoxelizer final : public v1::Voxelizer::Service {
 public:
  explicit FakeVoxelizer(BitVolume volume) : volume_(std::move(volume)) {}

  std::atomic<Reply> reply{Reply::kGood};

  Upload last_upload() {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_upload_;
  }
  const BitVolume& volume() const { return volume_; }

  grpc::Status GetServerInfo(grpc::ServerContext*, const v1::GetServerInfoRequest*,
                             v1::ServerInfo* info) override {
    info->set_version("fake-1");
    info->set_workers(2);
    info->mutable_limits()->set_max_resolution(4096);
    return grpc::Status::OK;
  }

  grpc::Status Voxelize(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::VoxelizeResponse, v1::VoxelizeRequest>* stream) override {
    Upload upload;
    v1::VoxelizeRequest request;
    bool have_options = false;
    while (stream->Read(&request)) {
      if (!have_options) {
        if (!request.has_options()) {
          return {grpc::StatusCode::INVALID_ARGUMENT, "the first message must be options"};
        }
        upload.options = request.options();
        have_options = true;
        continue;
      }
      if (!request.has_mesh_chunk()) {
        return {grpc::StatusCode::INVALID_ARGUMENT, "only mesh_chunk after the options"};
      }
      upload.chunk_sizes.push_back(request.mesh_chunk().size());
      upload.bytes += request.mesh_chunk();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      last_upload_ = upload;
    }
    if (!have_options) return {grpc::StatusCode::INVALID_ARGUMENT, "no options"};

    const Reply mode = reply.load();
    if (mode == Reply::kError) return {grpc::StatusCode::INVALID_ARGUMENT, kErrorMessage};
    if (mode == Reply::kSlow) {
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (!context->IsCancelled() && std::chrono::steady_clock::now() < give_up)
        std::this_thread::sleep_for(milliseconds(5));
      return {grpc::StatusCode::CANCELLED, "gave up"};
    }

    const glm::uvec3 d = volume_.dims();
    v1::VoxelizeResponse header;
    header.mutable_header()->set_nx(mode == Reply::kHugeHeader ? 100000 : d.x);
    header.mutable_header()->set_ny(d.y);
    header.mutable_header()->set_nz(d.z);
    header.mutable_header()->mutable_origin()->set_x(-1.5);
    header.mutable_header()->mutable_origin()->set_y(2.0);
    header.mutable_header()->mutable_origin()->set_z(0.25);
    header.mutable_header()->set_voxel_size(0.125);
    header.mutable_header()->set_job_id("job-7");
    header.mutable_header()->set_triangles(1234);

    std::vector<v1::VoxelizeResponse> runs;
    for (uint32_t x = 0; x < d.x; x += kSlabsPerMessage) {
      const uint32_t x_end = std::min(d.x, x + kSlabsPerMessage);
      v1::VoxelizeResponse message;
      message.mutable_runs()->set_x_begin(x);
      message.mutable_runs()->set_x_end(x_end);
      for (uint32_t r : EncodeRuns(volume_, x, x_end)) message.mutable_runs()->add_runs(r);
      runs.push_back(std::move(message));
    }
    switch (mode) {
      case Reply::kOutOfOrder: std::swap(runs[0], runs[1]); break;
      case Reply::kGap: runs.erase(runs.begin() + 1); break;
      case Reply::kOverlap: runs[1].mutable_runs()->set_x_begin(kSlabsPerMessage - 1); break;
      case Reply::kTruncatedRuns: runs[1].mutable_runs()->mutable_runs()->RemoveLast(); break;
      default: break;
    }

    v1::VoxelizeResponse summary;
    summary.mutable_summary()->set_solid_voxels(volume_.Count() + (mode == Reply::kBadCount));
    summary.mutable_summary()->set_crc32(VolumeCrc32(volume_) ^ (mode == Reply::kBadCrc));
    (*summary.mutable_summary()->mutable_stage_ms())["total"] = 1.5;

    v1::VoxelizeResponse progress;
    progress.mutable_progress()->set_stage("queued");
    stream->Write(progress);
    if (mode == Reply::kRunsBeforeHeader) stream->Write(runs[0]);
    stream->Write(header);
    if (mode == Reply::kSecondHeader) stream->Write(header);
    progress.mutable_progress()->set_stage("streaming");
    progress.mutable_progress()->set_fraction(0.5);
    stream->Write(progress);
    for (const v1::VoxelizeResponse& message : runs) stream->Write(message);
    if (mode != Reply::kNoSummary) stream->Write(summary);
    return grpc::Status::OK;
  }

 private:
  const BitVolume volume_;
  std::mutex mutex_;
  Upload last_upload_;
};

class VoxelizerClientTest : public testing::Test {
 protected:
  void SetUp() override {
    grpc::ServerBuilder builder;
    int port = 0;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(&service_);
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    ASSERT_GT(port, 0);
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_ENABLE_HTTP_PROXY, 0);  // a proxy in the environment must not apply
    client_ = std::make_unique<VoxelizerClient>(grpc::CreateCustomChannel(
        "127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials(), args));
  }
  void TearDown() override {
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  }

  StatusOr<RemoteResult> Call(Reply reply) {
    service_.reply = reply;
    v1::VoxelizeOptions options;
    options.set_resolution(64);
    return client_->Voxelize(std::string_view("draco"), options, milliseconds(10000));
  }

  // ny not a multiple of 64, and 11 slabs in messages of 3: the last one is short.
  FakeVoxelizer service_{Pattern({11, 70, 5}, 3)};
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<VoxelizerClient> client_;
};

TEST_F(VoxelizerClientTest, DecodesTheExactVolumeAndGrid) {
  std::vector<std::string> stages;  // consecutive repeats folded
  std::vector<double> downloaded;
  v1::VoxelizeOptions options;
  options.set_resolution(64);
  options.set_label("exact");
  StatusOr<RemoteResult> result = client_->Voxelize(
      std::string_view("draco bytes"), options, milliseconds(10000), size_t(1) << 20,
      [&](std::string_view stage, double fraction) {
        if (stages.empty() || stages.back() != stage) stages.emplace_back(stage);
        if (stage == "download") downloaded.push_back(fraction);
      });
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->volume, service_.volume());
  EXPECT_GT(result->volume.Count(), 0u);
  EXPECT_EQ(result->grid.dims, glm::uvec3(11, 70, 5));
  EXPECT_EQ(result->grid.origin, glm::dvec3(-1.5, 2.0, 0.25));
  EXPECT_EQ(result->grid.voxel_size, 0.125);
  EXPECT_EQ(result->header.job_id(), "job-7");
  EXPECT_EQ(result->header.triangles(), 1234u);
  EXPECT_EQ(result->summary.solid_voxels(), service_.volume().Count());
  EXPECT_EQ(result->summary.stage_ms().at("total"), 1.5);
  // The client's own stages around the server's Progress messages ("queued", "streaming").
  EXPECT_EQ(stages, (std::vector<std::string>{"upload", "queue+voxelize", "queued", "streaming",
                                              "download"}));
  // 11 slabs in messages of 3.
  EXPECT_EQ(downloaded, (std::vector<double>{3.0 / 11, 6.0 / 11, 9.0 / 11, 1.0}));
  const Upload upload = service_.last_upload();
  EXPECT_EQ(upload.options.label(), "exact");
  EXPECT_EQ(upload.options.resolution(), 64u);
  EXPECT_EQ(upload.bytes, "draco bytes");
}

TEST_F(VoxelizerClientTest, LargeUploadsArriveInBoundedChunksAndReassembleExactly) {
  std::vector<uint8_t> mesh((size_t(9) << 20) + 12345);
  std::mt19937 rng(5);
  for (uint8_t& b : mesh) b = uint8_t(rng());
  for (size_t chunk_bytes : {size_t(1) << 20, size_t(300000), size_t(3) << 20}) {
    SCOPED_TRACE(chunk_bytes);
    StatusOr<RemoteResult> result =
        client_->Voxelize(mesh, v1::VoxelizeOptions(), milliseconds(30000), chunk_bytes);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    const Upload upload = service_.last_upload();
    EXPECT_EQ(upload.chunk_sizes.size(), (mesh.size() + chunk_bytes - 1) / chunk_bytes);
    for (size_t size : upload.chunk_sizes) EXPECT_LE(size, chunk_bytes);
    ASSERT_EQ(upload.bytes.size(), mesh.size());
    EXPECT_TRUE(std::equal(mesh.begin(), mesh.end(),
                           reinterpret_cast<const uint8_t*>(upload.bytes.data())));
  }
}

TEST_F(VoxelizerClientTest, OneChunkOverTheTransportLimitIsResourceExhausted) {
  // gRPC's default 4 MiB receive limit is why uploads are chunked at all.
  const std::string mesh(size_t(5) << 20, 'm');
  const StatusOr<RemoteResult> result =
      client_->Voxelize(mesh, v1::VoxelizeOptions(), milliseconds(30000), mesh.size());
  EXPECT_EQ(result.status().code(), StatusCode::kResourceExhausted) << result.status().ToString();
}

TEST_F(VoxelizerClientTest, EmptyUploadSendsOnlyTheOptions) {
  StatusOr<RemoteResult> result =
      client_->Voxelize(std::string_view(), v1::VoxelizeOptions(), milliseconds(10000));
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_TRUE(service_.last_upload().chunk_sizes.empty());
}

TEST_F(VoxelizerClientTest, ZeroChunkBytesIsInvalid) {
  EXPECT_EQ(client_->Voxelize(std::string_view("x"), v1::VoxelizeOptions(), milliseconds(0), 0)
                .status()
                .code(),
            StatusCode::kInvalidArgument);
}

TEST_F(VoxelizerClientTest, ServerErrorsKeepTheirCodeAndMessage) {
  const StatusOr<RemoteResult> result = Call(Reply::kError);
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(result.status().message(), kErrorMessage);
}

TEST_F(VoxelizerClientTest, PassedDeadlineIsDeadlineExceededSoon) {
  service_.reply = Reply::kSlow;
  const auto start = std::chrono::steady_clock::now();
  const StatusOr<RemoteResult> result =
      client_->Voxelize(std::string_view("draco"), v1::VoxelizeOptions(), milliseconds(200));
  const auto elapsed = std::chrono::steady_clock::now() - start;
  EXPECT_EQ(result.status().code(), StatusCode::kDeadlineExceeded) << result.status().ToString();
  EXPECT_GE(elapsed, milliseconds(150));
  EXPECT_LT(elapsed, std::chrono::seconds(5));
}

TEST_F(VoxelizerClientTest, GridOverTheClientLimitIsResourceExhausted) {
  const StatusOr<RemoteResult> result = Call(Reply::kHugeHeader);
  EXPECT_EQ(result.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(result.status().message().find("max_dim"), std::string::npos)
      << result.status().message();
}

// The streamed call hands on every slab in order, holds no volume, and says whether the slabs
// check out only at the end.
TEST_F(VoxelizerClientTest, StreamedCallHandsOnEverySlabInOrderThenChecks) {
  for (Reply reply : {Reply::kGood, Reply::kBadCrc}) {
    service_.reply = reply;
    const glm::uvec3 d = service_.volume().dims();
    BitVolume received(d);
    std::vector<uint32_t> order;
    Grid started;
    SlabReceiver receiver;
    receiver.start = [&](const Grid& grid, const v1::VolumeHeader& header) {
      started = grid;
      EXPECT_EQ(header.job_id(), "job-7");
      EXPECT_TRUE(order.empty());
      return Status::Ok();
    };
    receiver.slab = [&](uint32_t x, const BitVolume& slab) {
      EXPECT_EQ(slab.dims(), glm::uvec3(1, d.y, d.z));
      received.OrAt(slab, glm::uvec3(x, 0, 0));
      order.push_back(x);
      return Status::Ok();
    };
    v1::VoxelizeOptions options;
    const StatusOr<RemoteResult> result =
        client_->VoxelizeStreamed(std::string_view("draco"), options, receiver, milliseconds(10000));
    std::vector<uint32_t> expected(d.x);
    for (uint32_t x = 0; x < d.x; ++x) expected[x] = x;
    EXPECT_EQ(order, expected);
    EXPECT_EQ(received, service_.volume());
    EXPECT_EQ(started.dims, d);
    if (reply == Reply::kGood) {
      ASSERT_TRUE(result.ok()) << result.status().ToString();
      EXPECT_EQ(result->volume.word_count(), 0u);
      EXPECT_EQ(result->summary.solid_voxels(), service_.volume().Count());
    } else {
      EXPECT_EQ(result.status().code(), StatusCode::kInternal);
      EXPECT_NE(result.status().message().find("checksum mismatch"), std::string::npos);
    }
  }
}

TEST_F(VoxelizerClientTest, StreamedCallStopsAtTheReceiversError) {
  service_.reply = Reply::kGood;
  int slabs = 0;
  SlabReceiver receiver;
  receiver.slab = [&](uint32_t x, const BitVolume&) {
    ++slabs;
    return x == 4 ? Internal("disk full") : Status::Ok();
  };
  const StatusOr<RemoteResult> result = client_->VoxelizeStreamed(
      std::string_view("draco"), v1::VoxelizeOptions(), receiver, milliseconds(10000));
  EXPECT_EQ(result.status().code(), StatusCode::kInternal);
  EXPECT_EQ(result.status().message(), "disk full");
  EXPECT_EQ(slabs, 5);
}

TEST_F(VoxelizerClientTest, GetServerInfoReturnsTheServersAnswer) {
  const StatusOr<v1::ServerInfo> info = client_->GetServerInfo(milliseconds(5000));
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->version(), "fake-1");
  EXPECT_EQ(info->workers(), 2u);
  EXPECT_EQ(info->limits().max_resolution(), 4096u);
}

TEST(VoxelizerClientNoServerTest, UnreachableServerIsUnavailable) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_ENABLE_HTTP_PROXY, 0);
  // Port 1 on loopback: nothing listens there, so the connection is refused at once.
  VoxelizerClient client(
      grpc::CreateCustomChannel("127.0.0.1:1", grpc::InsecureChannelCredentials(), args));
  const StatusOr<v1::ServerInfo> info = client.GetServerInfo(milliseconds(5000));
  EXPECT_EQ(info.status().code(), StatusCode::kUnavailable) << info.status().ToString();
}

// Replies that break the stream's grammar or fail the check: each is an error naming it.
struct BrokenReply {
  Reply reply;
  const char* name;
  const char* message_part;
};

class VoxelizerClientBrokenReplyTest : public VoxelizerClientTest,
                                       public testing::WithParamInterface<BrokenReply> {};

TEST_P(VoxelizerClientBrokenReplyTest, IsAnInternalErrorNamingTheProblem) {
  const StatusOr<RemoteResult> result = Call(GetParam().reply);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().code(), StatusCode::kInternal);
  EXPECT_NE(result.status().message().find(GetParam().message_part), std::string::npos)
      << result.status().message();
}

INSTANTIATE_TEST_SUITE_P(
    All, VoxelizerClientBrokenReplyTest,
    testing::Values(BrokenReply{Reply::kBadCrc, "BadCrc", "checksum mismatch"},
                    BrokenReply{Reply::kBadCount, "BadCount", "solid voxel count mismatch"},
                    BrokenReply{Reply::kOutOfOrder, "OutOfOrder", "leave out"},
                    BrokenReply{Reply::kOverlap, "Overlap", "overlap"},
                    BrokenReply{Reply::kGap, "Gap", "leave out"},
                    BrokenReply{Reply::kTruncatedRuns, "TruncatedRuns", "voxels of slabs"},
                    BrokenReply{Reply::kRunsBeforeHeader, "RunsBeforeHeader", "before the header"},
                    BrokenReply{Reply::kNoSummary, "NoSummary", "without a summary"},
                    BrokenReply{Reply::kSecondHeader, "SecondHeader", "second header"}),
    [](const testing::TestParamInfo<BrokenReply>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace voxel::client
