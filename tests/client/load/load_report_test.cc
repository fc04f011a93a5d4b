#include "client/load/invalid_requests.h"
#include "client/load/load_report.h"

#include <algorithm>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/load/latency_stats.h"
#include "client/load/load_generator.h"

namespace voxel::client {
namespace {

TEST(LatencyStatsTest, NearestRankPercentilesAndABucketForEveryCall) {
  std::vector<double> ms;
  for (int i = 1; i <= 200; ++i) ms.push_back(double(i));
  std::shuffle(ms.begin(), ms.end(), std::mt19937(3));
  const LatencySummary s = SummarizeLatencies(ms, 10);
  EXPECT_EQ(s.count, 200u);
  EXPECT_EQ(s.min_ms, 1.0);
  EXPECT_EQ(s.max_ms, 200.0);
  EXPECT_DOUBLE_EQ(s.mean_ms, 100.5);
  EXPECT_EQ(s.p50_ms, 100.0);
  EXPECT_EQ(s.p90_ms, 180.0);
  EXPECT_EQ(s.p95_ms, 190.0);
  EXPECT_EQ(s.p99_ms, 198.0);
  ASSERT_EQ(s.histogram.size(), 10u);
  size_t total = 0;
  for (const auto& b : s.histogram) total += b.count;
  EXPECT_EQ(total, 200u);
  EXPECT_EQ(s.histogram.back().upper_ms, 200.0);
  EXPECT_EQ(s.histogram.front().count, 20u);  // 1..20.9
}

TEST(LatencyStatsTest, EmptyAndSingle) {
  EXPECT_EQ(SummarizeLatencies({}).count, 0u);
  const LatencySummary one = SummarizeLatencies({7.5});
  EXPECT_EQ(one.p99_ms, 7.5);
  size_t total = 0;
  for (const auto& b : one.histogram) total += b.count;
  EXPECT_EQ(total, 1u);
}

TEST(LoadReportTest, CountsCodesAndMessagesAndFormatsEveryKey) {
  LoadRun run;
  run.wall_s = 2.0;
  for (int i = 0; i < 6; ++i) {
    CallRecord ok;
    ok.latency_ms = 10.0 + i;
    ok.voxels = 1000;
    ok.upload_bytes = 500'000;
    run.calls.push_back(ok);
  }
  CallRecord refused;
  refused.code = StatusCode::kResourceExhausted;
  refused.message = "queue full";
  refused.latency_ms = 1.0;
  run.calls.push_back(refused);
  run.calls.push_back(refused);
  const LoadReport r = SummarizeLoad(run);
  EXPECT_EQ(r.count, 8u);
  EXPECT_EQ(r.errors, 2u);
  EXPECT_DOUBLE_EQ(r.error_rate, 0.25);
  EXPECT_DOUBLE_EQ(r.rps, 4.0);
  EXPECT_DOUBLE_EQ(r.voxels_per_s, 3000.0);
  EXPECT_DOUBLE_EQ(r.upload_mb_per_s, 1.5);  // 6 x 0.5 MB in 2 s
  EXPECT_EQ(r.status_codes.at("OK"), 6u);
  EXPECT_EQ(r.status_codes.at("RESOURCE_EXHAUSTED"), 2u);
  EXPECT_EQ(r.error_messages.at("RESOURCE_EXHAUSTED: queue full"), 2u);

  const std::string text_json = FormatJson(r);
  ASSERT_TRUE(nlohmann::json::accept(text_json)) << text_json;
  const nlohmann::json json = nlohmann::json::parse(text_json);
  EXPECT_EQ(json["count"], 8) << text_json;
  EXPECT_EQ(json["errors"], 2);
  EXPECT_EQ(json["rps"], 4.0);
  EXPECT_EQ(json["latency_ms"]["max"], 15.0);
  for (const char* key : {"p50", "p90", "p99"}) EXPECT_TRUE(json["latency_ms"][key].is_number()) << key;
  EXPECT_EQ(json["status_codes"], (nlohmann::json{{"OK", 6}, {"RESOURCE_EXHAUSTED", 2}}));
  EXPECT_EQ(json["error_messages"], (nlohmann::json{{"RESOURCE_EXHAUSTED: queue full", 2}}));
  uint64_t bucketed = 0;
  for (const nlohmann::json& bucket : json["histogram"]) bucketed += bucket["count"].get<uint64_t>();
  EXPECT_EQ(bucketed, 8u) << "the histogram counts every call";
  const std::string text = FormatText(r);
  EXPECT_NE(text.find("RESOURCE_EXHAUSTED: 2"), std::string::npos) << text;
  EXPECT_NE(text.find("[2] RESOURCE_EXHAUSTED: queue full"), std::string::npos) << text;
  const std::string csv = FormatCsv(r);
  EXPECT_NE(csv.find("\n8,2,0.250,"), std::string::npos) << csv;
}

TEST(LoadReportTest, InvalidRequestsCountAsErrorsOnlyWhenRefusedWithAnotherCode) {
  LoadRun run;
  run.wall_s = 1.0;
  CallRecord ok;
  CallRecord refused;
  refused.code = StatusCode::kInvalidArgument;
  refused.expected = StatusCode::kInvalidArgument;
  refused.message = "mesh_chunk: not a Draco mesh";
  CallRecord accepted;  // an invalid request the server voxelized: a finding
  accepted.expected = StatusCode::kInvalidArgument;
  CallRecord crashed;  // an invalid request that broke the call
  crashed.code = StatusCode::kUnavailable;
  crashed.expected = StatusCode::kInvalidArgument;
  crashed.message = "Socket closed";
  run.calls = {ok, ok, refused, refused, refused, accepted, crashed};
  const LoadReport r = SummarizeLoad(run);
  EXPECT_EQ(r.count, 7u);
  EXPECT_EQ(r.verified, 3u);  // the two valid calls and the accepted invalid one
  EXPECT_EQ(r.invalid_sent, 5u);
  EXPECT_EQ(r.invalid_refused, 3u);
  EXPECT_EQ(r.errors, 2u);
  EXPECT_EQ(r.error_messages.at("OK:  (expected INVALID_ARGUMENT)"), 1u);
  EXPECT_EQ(r.error_messages.at("UNAVAILABLE: Socket closed (expected INVALID_ARGUMENT)"), 1u);
  EXPECT_EQ(r.error_messages.count("INVALID_ARGUMENT: mesh_chunk: not a Draco mesh"), 0u);
  const nlohmann::json json = nlohmann::json::parse(FormatJson(r));
  EXPECT_EQ(json["invalid"], (nlohmann::json{{"sent", 5}, {"refused_as_expected", 3}}));
  EXPECT_EQ(json["verified"], 3);
}

// The server refusing each kind is VoxelizeServiceTest.EveryInvalidRequestKindGetsItsExpectedCode.
TEST(InvalidRequestsTest, EveryKindExpectsInvalidArgumentAndIsDeterministic) {
  voxelizer::v1::VoxelizeOptions options;
  options.set_resolution(32);
  const std::vector<InvalidRequest> kinds = MakeInvalidRequests(std::string(100, 'x'), options);
  ASSERT_GE(kinds.size(), 8u);
  for (const InvalidRequest& k : kinds) EXPECT_EQ(k.expected, StatusCode::kInvalidArgument) << k.name;
  EXPECT_EQ(kinds[0].draco.size(), 50u) << kinds[0].name;
  EXPECT_EQ(MakeInvalidRequests("abc", options)[1].draco, kinds[1].draco) << "deterministic";
}

// A closed loop against a port where nothing listens backs off between UNAVAILABLE calls
// instead of retrying as fast as they fail (it made ~490k attempts in 11 s before).
TEST(LoadGeneratorTest, ClosedLoopBacksOffWhileTheServerIsAway) {
  LoadPlan plan;
  plan.targets = {"127.0.0.1:1"};
  plan.concurrency = 2;
  plan.duration = std::chrono::milliseconds(1500);
  const LoadRun run = RunLoad(plan, {LoadTestMesh{"none", std::string("x")}});
  ASSERT_FALSE(run.calls.empty());
  for (const CallRecord& call : run.calls) EXPECT_EQ(call.code, StatusCode::kUnavailable);
  // 20, 40, 80, ... ms per worker: about 7 calls each in 1.5 s; never hundreds.
  EXPECT_LE(run.calls.size(), 30u);
}

}  // namespace
}  // namespace voxel::client
