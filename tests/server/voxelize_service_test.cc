// The service end to end over a real channel on 127.0.0.1: results, limits, bad input,
// admission, deadlines, cancellation, concurrency and lost contexts.
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "client/load/invalid_requests.h"
#include "common/rle.h"
#include "tests/gpu/context_pool_test_util.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

// Sends `requests` as they are (for protocol abuse the client library refuses to produce), then
// reads the reply to the end. Counts the runs messages seen.
grpc::Status RawCall(const TestServer& t, const std::vector<v1::VoxelizeRequest>& requests,
                     int* runs_messages = nullptr) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + 30s * kSlowdown);
  auto stream = t.stub->Voxelize(&context);
  for (const v1::VoxelizeRequest& r : requests)
    if (!stream->Write(r)) break;
  stream->WritesDone();
  v1::VoxelizeResponse response;
  int runs = 0;
  while (stream->Read(&response)) runs += response.has_runs() ? 1 : 0;
  if (runs_messages) *runs_messages = runs;
  return stream->Finish();
}

v1::VoxelizeRequest OptionsMessage(const v1::VoxelizeOptions& options) {
  v1::VoxelizeRequest r;
  *r.mutable_options() = options;
  return r;
}

v1::VoxelizeRequest ChunkMessage(const std::string& bytes) {
  v1::VoxelizeRequest r;
  r.set_mesh_chunk(bytes);
  return r;
}

void ExpectServes(const TestServer& t, const std::string& draco) {
  StatusOr<client::RemoteResult> r = t.client->Voxelize(draco, Resolution(16), 30s);
  ASSERT_TRUE(r.ok()) << "the server stopped serving: " << r.status().ToString();
  EXPECT_GT(r->volume.Count(), 0u);
}

TEST(VoxelizeServiceTest, StreamedVolumeEqualsTheEngineAndTheChecksumMatches) {
  ServerHooks hooks;
  hooks.chunk_bytes = 200;  // many runs messages, so that seams between them are exercised
  TestServer t = StartServer(TestConfig(), hooks);
  ASSERT_TRUE(t.server);

  const std::string sphere = EncodeDraco(TestSphere());
  const std::string torus = EncodeDraco(MakeTorus({0, 0, 0}, 1.0, 0.35, 48, 16), {.quantization_bits = 14});
  v1::VoxelizeOptions padded = Resolution(40);
  padded.set_padding(2);
  padded.set_cubic(true);
  v1::VoxelizeOptions surface = Resolution(33);
  surface.set_mode(v1::MODE_SOLID_AND_SURFACE);
  surface.set_method(v1::METHOD_TRADITIONAL);
  surface.set_label("torus \"with\" surface");
  v1::VoxelizeOptions by_size;
  by_size.set_voxel_size(0.07);

  for (const auto& [name, draco, options] :
       std::vector<std::tuple<std::string, std::string, v1::VoxelizeOptions>>{
           {"sphere", sphere, Resolution(48)},
           {"sphere padded cubic", sphere, padded},
           {"torus surface", torus, surface},
           {"torus voxel size", torus, by_size}}) {
    SCOPED_TRACE(name);
    StatusOr<client::RemoteResult> r = t.client->Voxelize(draco, options, 30s, 4096);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    const BitVolume expected = EngineVolume(draco, options);
    ASSERT_EQ(r->volume.dims(), expected.dims());
    EXPECT_TRUE(r->volume == expected) << r->volume.Count() << " vs " << expected.Count();
    EXPECT_EQ(r->summary.crc32(), VolumeCrc32(expected));
    EXPECT_EQ(r->summary.solid_voxels(), expected.Count());
    EXPECT_EQ(r->header.job_id().size(), 16u);
    EXPECT_GT(r->header.triangles(), 0u);
    for (const char* stage : {"upload", "decode", "queue", "prep", "draw", "vote", "encode", "total"})
      EXPECT_TRUE(r->summary.stage_ms().count(stage)) << stage;
  }

  int runs = 0;
  grpc::Status status = RawCall(t, {OptionsMessage(Resolution(48)), ChunkMessage(sphere)}, &runs);
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_GT(runs, 5);
}

// Progress: "queued" (with the jobs ahead), then "voxelizing" from 0 to 1 as the slabs are made,
// all before the summary (the client reports them before Voxelize returns).
TEST(VoxelizeServiceTest, A512CubedJobStreamsProgressBeforeItsSummary) {
  TestServer t = StartServer(TestConfig(1));
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  std::vector<std::pair<std::string, double>> seen;
  StatusOr<client::RemoteResult> r = t.client->Voxelize(
      sphere, Resolution(512), 60s, size_t(1) << 20, [&](std::string_view stage, double fraction) {
        if (stage == "queued" || stage == "voxelizing") seen.emplace_back(stage, fraction);
      });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_GE(seen.size(), 3u);
  EXPECT_EQ(seen[0], (std::pair<std::string, double>("queued", 0.0)));
  EXPECT_EQ(seen[1], (std::pair<std::string, double>("voxelizing", 0.0)));
  EXPECT_EQ(seen.back(), (std::pair<std::string, double>("voxelizing", 1.0)));
  for (size_t i = 2; i < seen.size(); ++i) EXPECT_GT(seen[i].second, seen[i - 1].second) << i;
}

TEST(VoxelizeServiceTest, MeshOverEightMiBUploadsInChunks) {
  // ~720k triangles stored sequentially and unquantized: over 8 MiB, so over gRPC's 4 MiB
  // message limit; the client sends it in 1 MiB chunks.
  const Mesh big = MakeUvSphere({0, 0, 0}, 1.0, 600, 601);
  const std::string draco = EncodeDraco(big, {.sequential = true, .speed = 10});
  ASSERT_GT(draco.size(), size_t(8) << 20);
  TestServer t = StartServer(TestConfig(1));
  ASSERT_TRUE(t.server);
  StatusOr<client::RemoteResult> r = t.client->Voxelize(draco, Resolution(48), 60s * kSlowdown);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->header.triangles(), big.triangles.size());
  EXPECT_TRUE(r->volume == EngineVolume(draco, Resolution(48)));
}

TEST(VoxelizeServiceTest, BadInputsGetTheirStatusAndTheServerKeepsServing) {
  ServerConfig config = TestConfig();
  config.max_upload_bytes = 64 << 10;
  config.max_resolution = 512;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  const std::string good = EncodeDraco(TestSphere());

  std::string random(3000, '\0');
  uint32_t state = 99;
  for (char& c : random) c = char((state = state * 1664525u + 1013904223u) >> 24);
  Mesh nan_mesh = MakeBox({0, 0, 0}, {1, 1, 1});
  nan_mesh.positions[2].x = std::numeric_limits<float>::quiet_NaN();
  const std::string empty_mesh = EncodeDraco(Mesh{}, {.sequential = true});

  struct Case {
    std::string name;
    std::vector<v1::VoxelizeRequest> requests;
    grpc::StatusCode code;
    std::string words;  // the message must contain these
  };
  std::vector<Case> cases = {
      {"random bytes", {OptionsMessage(Resolution(16)), ChunkMessage(random)},
       grpc::StatusCode::INVALID_ARGUMENT, "mesh:"},
      {"truncated draco", {OptionsMessage(Resolution(16)), ChunkMessage(good.substr(0, good.size() / 2))},
       grpc::StatusCode::INVALID_ARGUMENT, "mesh:"},
      {"point cloud", {OptionsMessage(Resolution(16)), ChunkMessage(EncodePointCloud())},
       grpc::StatusCode::INVALID_ARGUMENT, "point cloud"},
      {"nan coordinates", {OptionsMessage(Resolution(16)), ChunkMessage(EncodeDraco(nan_mesh, {.sequential = true}))},
       grpc::StatusCode::INVALID_ARGUMENT, "not finite"},
      {"resolution 0", {OptionsMessage(Resolution(0)), ChunkMessage(good)},
       grpc::StatusCode::INVALID_ARGUMENT, "options.resolution"},
      {"resolution over the limit", {OptionsMessage(Resolution(513)), ChunkMessage(good)},
       grpc::StatusCode::INVALID_ARGUMENT, "options.resolution"},
      {"missing options", {ChunkMessage(good)}, grpc::StatusCode::INVALID_ARGUMENT, "options: missing"},
      {"nothing at all", {}, grpc::StatusCode::INVALID_ARGUMENT, "options: missing"},
      {"options twice", {OptionsMessage(Resolution(16)), OptionsMessage(Resolution(16)), ChunkMessage(good)},
       grpc::StatusCode::INVALID_ARGUMENT, "options: sent twice"},
      {"no mesh", {OptionsMessage(Resolution(16))}, grpc::StatusCode::INVALID_ARGUMENT, "mesh_chunk"},
      {"empty message", {v1::VoxelizeRequest()}, grpc::StatusCode::INVALID_ARGUMENT, "part"},
      {"upload over the limit",
       {OptionsMessage(Resolution(16)), ChunkMessage(std::string(40 << 10, 'x')),
        ChunkMessage(std::string(40 << 10, 'x'))},
       grpc::StatusCode::RESOURCE_EXHAUSTED, "max_upload_bytes"},
  };
  if (!empty_mesh.empty())
    cases.push_back({"zero triangles", {OptionsMessage(Resolution(16)), ChunkMessage(empty_mesh)},
                     grpc::StatusCode::INVALID_ARGUMENT, "no triangles"});
  v1::VoxelizeOptions unknown_mode = Resolution(16);
  unknown_mode.set_mode(v1::Mode(42));
  cases.push_back({"unknown mode", {OptionsMessage(unknown_mode), ChunkMessage(good)},
                   grpc::StatusCode::INVALID_ARGUMENT, "options.mode"});

  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const grpc::Status status = RawCall(t, c.requests);
    EXPECT_EQ(status.error_code(), c.code) << status.error_message();
    EXPECT_NE(status.error_message().find(c.words), std::string::npos) << status.error_message();
    ExpectServes(t, good);
  }
  // A real client's upload over the limit ends the same way.
  StatusOr<client::RemoteResult> big =
      t.client->Voxelize(std::string(200 << 10, 'x'), Resolution(16), 30s, 16 << 10);
  EXPECT_EQ(big.status().code(), StatusCode::kResourceExhausted) << big.status().ToString();
  EXPECT_GE(t.Outcome("INVALID_ARGUMENT"), cases.size() - 1);
}

// The requests voxelize-load --invalid-fraction mixes in (the soak test's bad calls).
TEST(VoxelizeServiceTest, EveryInvalidRequestKindGetsItsExpectedCode) {
  TestServer t = StartServer(TestConfig());
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  for (const client::InvalidRequest& bad : client::MakeInvalidRequests(sphere, Resolution(16))) {
    StatusOr<client::RemoteResult> r = t.client->Voxelize(bad.draco, bad.options, 30s);
    EXPECT_EQ(r.status().code(), bad.expected) << bad.name << ": " << r.status().ToString();
  }
  ExpectServes(t, sphere);
}

TEST(VoxelizeServiceTest, GridOverTheMemoryBudgetIsResourceExhausted) {
  ServerConfig config = TestConfig();
  config.memory_budget_bytes = 1 << 20;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  client::CallDetails details;
  StatusOr<client::RemoteResult> r =
      t.client->Voxelize(sphere, Resolution(400), 30s, 1 << 20, nullptr, &details);
  EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(r.status().message().find("memory budget"), std::string::npos) << r.status().message();
  EXPECT_FALSE(details.retry_pushback.has_value()) << "a job over the whole budget never fits";
  ExpectServes(t, sphere);
}

TEST(VoxelizeServiceTest, FullQueueAnswersResourceExhaustedAtOnce) {
  auto gate = std::make_shared<Gate>();
  TestServer t = StartServer(TestConfig(/*workers=*/1, /*queue_capacity=*/1), GatedHooks(gate));
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  auto running = StartCall(t, sphere, Resolution(16), 30s);
  ASSERT_TRUE(gate->WaitBegun(1));
  auto queued = StartCall(t, sphere, Resolution(16), 30s);
  ASSERT_TRUE(Eventually([&] { return t.Info().queue_depth() == 1; }));

  const auto start = std::chrono::steady_clock::now();
  client::CallDetails details;
  StatusOr<client::RemoteResult> refused =
      t.client->Voxelize(sphere, Resolution(16), 30s, 1 << 20, nullptr, &details);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
  EXPECT_EQ(refused.status().code(), StatusCode::kResourceExhausted) << refused.status().ToString();
  EXPECT_NE(refused.status().message().find("queue full"), std::string::npos);
  // The refusal tells clients to come back (gRFC A6's trailer), unlike limits that never pass.
  ASSERT_TRUE(details.retry_pushback.has_value());
  EXPECT_GT(details.retry_pushback->count(), 0);

  gate->Open();
  running->Join();
  queued->Join();
  EXPECT_TRUE(running->result->ok()) << running->result->status().ToString();
  EXPECT_TRUE(queued->result->ok()) << queued->result->status().ToString();
}

TEST(VoxelizeServiceTest, DeadlineWhileQueuedEndsTheCallAndTheJobNeverRuns) {
  auto gate = std::make_shared<Gate>();
  TestServer t = StartServer(TestConfig(1, 4), GatedHooks(gate));
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  auto running = StartCall(t, sphere, Resolution(16), 30s);
  ASSERT_TRUE(gate->WaitBegun(1));

  StatusOr<client::RemoteResult> late = t.client->Voxelize(sphere, Resolution(16), 300ms);
  EXPECT_EQ(late.status().code(), StatusCode::kDeadlineExceeded) << late.status().ToString();
  // The server's deadline runs from when the call reached it, a little after the client's: let
  // it pass too before the worker is freed (a clean-clone run once freed it just before).
  std::this_thread::sleep_for(200ms);
  gate->Open();
  running->Join();
  ASSERT_TRUE(running->result->ok()) << running->result->status().ToString();
  // The expired job is dropped when the worker reaches it, without running. Its outcome is
  // DEADLINE_EXCEEDED when the server's own deadline fired first, CANCELLED when the client's
  // cancellation at its deadline arrived first (the server's deadline runs a little later; a
  // loaded clean-clone run saw that).
  ASSERT_TRUE(Eventually(
      [&] { return t.Outcome("DEADLINE_EXCEEDED") + t.Outcome("CANCELLED") == 1; }));
  EXPECT_EQ(gate->Begun(), 1);
  ExpectServes(t, sphere);
}

TEST(VoxelizeServiceTest, DeadlineWhileRunningStopsTheJobAndFreesTheWorker) {
  auto gate = std::make_shared<Gate>();
  TestServer t = StartServer(TestConfig(1, 4), GatedHooks(gate));
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  StatusOr<client::RemoteResult> late = t.client->Voxelize(sphere, Resolution(16), 400ms);
  EXPECT_EQ(late.status().code(), StatusCode::kDeadlineExceeded) << late.status().ToString();
  EXPECT_TRUE(gate->WaitStopped(1));  // left the pass through its token, not the gate
  EXPECT_TRUE(Eventually([&] {
    const v1::ServerInfo info = t.Info();
    return info.running() == 0 && info.queue_depth() == 0;
  }));
  gate->Open();
  ExpectServes(t, sphere);
}

// A job that runs too long (an unbatched mesh of many parts) is bounded by the server, whatever
// deadline its client set (none here).
TEST(VoxelizeServiceTest, MaxCallTimeStopsAJobWhoseClientSetNoDeadline) {
  auto gate = std::make_shared<Gate>();
  ServerConfig config = TestConfig(1, 4);
  config.max_call_time = 400ms * kSlowdown;
  TestServer t = StartServer(config, GatedHooks(gate));
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  StatusOr<client::RemoteResult> late = t.client->Voxelize(sphere, Resolution(16), 0ms);
  EXPECT_EQ(late.status().code(), StatusCode::kDeadlineExceeded) << late.status().ToString();
  EXPECT_NE(late.status().message().find("--max-call-ms of " + std::to_string(config.max_call_time.count())),
            std::string::npos)
      << late.status().message();
  EXPECT_TRUE(gate->WaitStopped(1));  // left the pass through its token, not the gate
  gate->Open();
  ExpectServes(t, sphere);
}

TEST(VoxelizeServiceTest, ClientCancellingWhileRunningFreesTheWorker) {
  auto gate = std::make_shared<Gate>();
  TestServer t = StartServer(TestConfig(1, 4), GatedHooks(gate));
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  {
    grpc::ClientContext context;
    auto stream = t.stub->Voxelize(&context);
    ASSERT_TRUE(stream->Write(OptionsMessage(Resolution(16))));
    ASSERT_TRUE(stream->Write(ChunkMessage(sphere)));
    stream->WritesDone();
    ASSERT_TRUE(gate->WaitBegun(1));
    context.TryCancel();
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  }
  EXPECT_TRUE(gate->WaitStopped(1));
  EXPECT_TRUE(Eventually([&] { return t.Info().running() == 0; }));
  EXPECT_TRUE(Eventually([&] { return t.Outcome("CANCELLED") == 1; }));
  gate->Open();
  ExpectServes(t, sphere);
}

TEST(VoxelizeServiceTest, ClientCancellingMidStreamEndsTheCallAndTheServerGoesOn) {
  ServerHooks hooks;
  hooks.chunk_bytes = 64;  // thousands of messages
  TestServer t = StartServer(TestConfig(1), hooks);
  ASSERT_TRUE(t.server);
  // A reader that stops reading: with a fixed 64 KiB window the server cannot write ahead of
  // it, so the ~300 KiB reply is still streaming when the client cancels.
  grpc::ChannelArguments args;
  args.SetInt("grpc.use_local_subchannel_pool", 1);
  args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 64 << 10);
  auto stub = v1::Voxelizer::NewStub(grpc::CreateCustomChannel(
      t.address(), grpc::InsecureChannelCredentials(), args));
  const std::string sphere = EncodeDraco(TestSphere());
  constexpr int kRounds = 3;
  for (int round = 0; round < kRounds; ++round) {
    grpc::ClientContext context;
    auto stream = stub->Voxelize(&context);
    ASSERT_TRUE(stream->Write(OptionsMessage(Resolution(256))));
    ASSERT_TRUE(stream->Write(ChunkMessage(sphere)));
    stream->WritesDone();
    v1::VoxelizeResponse response;
    auto read_past_progress = [&] {
      bool read = stream->Read(&response);
      while (read && response.has_progress()) read = stream->Read(&response);
      return read;
    };
    ASSERT_TRUE(read_past_progress());
    ASSERT_TRUE(response.has_header());
    ASSERT_TRUE(read_past_progress());
    ASSERT_TRUE(response.has_runs());
    std::this_thread::sleep_for(100ms);  // the server fills the window and waits
    context.TryCancel();
    while (stream->Read(&response)) {
    }
    EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  }
  EXPECT_TRUE(Eventually([&] { return t.Outcome("CANCELLED") == kRounds; }, 10s))
      << t.Info().DebugString();
  EXPECT_TRUE(Eventually([&] { return t.Info().running() == 0; }));
  ExpectServes(t, sphere);
}

TEST(VoxelizeServiceTest, EightConcurrentClientsGetTheSequentialResults) {
  TestServer t = StartServer(TestConfig(2, 16));
  ASSERT_TRUE(t.server);
  struct Job {
    std::string draco;
    v1::VoxelizeOptions options;
  };
  v1::VoxelizeOptions surface = Resolution(30);
  surface.set_mode(v1::MODE_SURFACE);
  v1::VoxelizeOptions traditional = Resolution(36);
  traditional.set_method(v1::METHOD_TRADITIONAL);
  Mesh boxes = MakeBox({1.2, 1.2, 1.2}, {9.7, 9.7, 9.7});
  AppendMesh(boxes, MakeBox({5.2, 5.2, 5.2}, {13.7, 13.7, 13.7}));
  const std::vector<Job> jobs = {
      {EncodeDraco(TestSphere()), Resolution(40)},
      {EncodeDraco(MakeTorus({0, 0, 0}, 1.0, 0.35, 48, 16)), traditional},
      {EncodeDraco(boxes), surface},
      {EncodeDraco(MakeBoxWithoutFace({2.3, 2.3, 2.3}, {10.7, 10.7, 10.7}, BoxFace::kMaxZ)),
       Resolution(24)},
  };
  std::vector<BitVolume> sequential;
  for (const Job& job : jobs) {
    StatusOr<client::RemoteResult> r = t.client->Voxelize(job.draco, job.options, 30s);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    sequential.push_back(std::move(r->volume));
  }

  constexpr int kClients = 8, kRounds = 2;
  std::vector<std::vector<std::pair<size_t, StatusOr<client::RemoteResult>>>> outcomes(kClients);
  std::vector<std::thread> clients;
  for (int c = 0; c < kClients; ++c)
    clients.emplace_back([&, c] {
      // Each client its own channel: separate connections, as separate processes would have.
      client::VoxelizerClient own(Connect(t.server->port()));
      for (int round = 0; round < kRounds; ++round)
        for (size_t i = 0; i < jobs.size(); ++i) {
          const size_t j = (i + c + round) % jobs.size();
          outcomes[c].emplace_back(j, own.Voxelize(jobs[j].draco, jobs[j].options, 60s * kSlowdown, 1024));
        }
    });
  for (std::thread& c : clients) c.join();
  for (int c = 0; c < kClients; ++c)
    for (const auto& [j, r] : outcomes[c]) {
      ASSERT_TRUE(r.ok()) << "client " << c << " job " << j << ": " << r.status().ToString();
      EXPECT_TRUE(r->volume == sequential[j]) << "client " << c << " job " << j;
    }
  EXPECT_EQ(t.Outcome("OK"), jobs.size() + kClients * kRounds * jobs.size());
}

TEST(VoxelizeServiceTest, LostContextEndsUnavailableAndTheWorkerRebuildsIt) {
  auto failures = std::make_shared<std::atomic<int>>(1);
  auto begun = std::make_shared<std::atomic<int>>(0);
  auto builds = std::make_shared<std::atomic<int>>(0);
  ServerHooks hooks;
  hooks.make_backend = [=]() -> StatusOr<std::unique_ptr<gpu::SliceBackend>> {
    builds->fetch_add(1);
    return std::unique_ptr<gpu::SliceBackend>(std::make_unique<gpu::testing::FlakyBackend>(
        std::make_unique<gpu::CpuSliceBackend>(1), failures, begun));
  };
  TestServer t = StartServer(TestConfig(1), hooks);
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  StatusOr<client::RemoteResult> lost = t.client->Voxelize(sphere, Resolution(16), 30s);
  EXPECT_EQ(lost.status().code(), StatusCode::kUnavailable) << lost.status().ToString();
  ExpectServes(t, sphere);
  EXPECT_EQ(builds->load(), 2);  // the first context, and its replacement
}

TEST(VoxelizeServiceTest, ServerInfoReportsLimitsDevicesAndOutcomes) {
  ServerConfig config = TestConfig(2, 5);
  config.max_upload_bytes = 12345678;
  config.max_resolution = 777;
  config.max_voxels = 88888888;
  config.max_triangles = 999999;
  config.memory_budget_bytes = uint64_t(3) << 30;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());
  ExpectServes(t, sphere);
  (void)t.client->Voxelize(sphere, Resolution(0), 30s);

  const v1::ServerInfo info = t.Info();
  EXPECT_FALSE(info.version().empty());
  ASSERT_EQ(info.devices_size(), 2);
  EXPECT_EQ(info.devices(0), "cpu");
  EXPECT_EQ(info.workers(), 2u);
  EXPECT_EQ(info.queue_capacity(), 5u);
  EXPECT_EQ(info.queue_depth(), 0u);
  EXPECT_EQ(info.running(), 0u);
  EXPECT_EQ(info.limits().max_upload_bytes(), 12345678u);
  EXPECT_EQ(info.limits().max_resolution(), 777u);
  EXPECT_EQ(info.limits().max_voxels(), 88888888u);
  EXPECT_EQ(info.limits().max_triangles(), 999999u);
  EXPECT_EQ(info.limits().memory_budget_bytes(), uint64_t(3) << 30);
  EXPECT_EQ(info.outcomes().at("OK"), 1u);
  EXPECT_EQ(info.outcomes().at("INVALID_ARGUMENT"), 1u);
  EXPECT_GT(info.uptime_s(), 0.0);
}

}  // namespace
}  // namespace voxel::server::testing
