#include "client/load_report.h"

#include <algorithm>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "client/latency_stats.h"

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

  const std::string json = FormatJson(r);
  for (const char* key : {"\"count\":8", "\"errors\":2", "\"rps\":4.000", "\"latency_ms\":{",
                          "\"p50\":", "\"p90\":", "\"p99\":", "\"max\":15.000",
                          "\"status_codes\":{\"OK\":6,\"RESOURCE_EXHAUSTED\":2}", "\"histogram\":["})
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  const std::string text = FormatText(r);
  EXPECT_NE(text.find("RESOURCE_EXHAUSTED: 2"), std::string::npos) << text;
  EXPECT_NE(text.find("[2] RESOURCE_EXHAUSTED: queue full"), std::string::npos) << text;
  const std::string csv = FormatCsv(r);
  EXPECT_NE(csv.find("\n8,2,0.250,"), std::string::npos) << csv;
}

}  // namespace
}  // namespace voxel::client
