// --metrics-listen: Prometheus text on /metrics, scraped over plain HTTP as Prometheus would.
#include <atomic>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "tests/server/metrics_scrape.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

TEST(MetricsTest, ScrapeShowsCallsByCodeQueueLatencyVoxelsAndRestarts) {
  ServerConfig config = TestConfig();
  config.metrics_listen = "127.0.0.1:0";
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  ASSERT_GT(t.server->metrics_port(), 0);

  const std::string sphere = EncodeDraco(TestSphere());
  ASSERT_TRUE(t.client->Voxelize(sphere, Resolution(16), 30s).ok());
  ASSERT_TRUE(t.client->Voxelize(sphere, Resolution(16), 30s).ok());
  EXPECT_FALSE(t.client->Voxelize(sphere, Resolution(0), 30s).ok());
  (void)t.Info();

  const std::string text = ScrapeMetrics(t.server->metrics_port());
  ASSERT_NE(text.find("200 OK"), std::string::npos) << text;
  for (const char* line : {
           "voxelizer_requests_total{code=\"OK\",method=\"Voxelize\"} 2",
           "voxelizer_requests_total{code=\"INVALID_ARGUMENT\",method=\"Voxelize\"} 1",
           "voxelizer_requests_total{code=\"OK\",method=\"GetServerInfo\"} 1",
           "voxelizer_queue_depth 0",
           "voxelizer_jobs_running 0",
           "voxelizer_memory_reserved_bytes 0",
           "voxelizer_context_restarts_total 0",
           "voxelizer_queue_wait_seconds_count 2",
           "voxelizer_call_duration_seconds_count{code=\"OK\"} 2",
           "voxelizer_call_duration_seconds_count{code=\"INVALID_ARGUMENT\"} 1",
           "# TYPE voxelizer_call_duration_seconds histogram",
       }) {
    EXPECT_NE(text.find(line), std::string::npos) << "missing: " << line << "\n" << text;
  }
  // Two 16^3 grids streamed (the sphere's box is a cube).
  EXPECT_NE(text.find("voxelizer_voxels_total 8192"), std::string::npos) << text;
}

// Shutdown frees the pool while Prometheus may still scrape: the exposer (which reads the pool)
// must stop first. Scrapes run across the whole shutdown; under ASan a use-after-free fails it.
TEST(MetricsTest, ScrapesDuringShutdownNeverReachAFreedPool) {
  for (int round = 0; round < 3; ++round) {
    ServerConfig config = TestConfig();
    config.metrics_listen = "127.0.0.1:0";
    TestServer t = StartServer(config);
    ASSERT_TRUE(t.server);
    const int port = t.server->metrics_port();
    std::atomic<bool> stop{false};
    std::atomic<int> scrapes{0};
    std::thread scraper([&] {
      while (!stop) {
        (void)ScrapeMetrics(port);
        ++scrapes;
      }
    });
    for (int i = 0; i < 5000 && scrapes < 3; ++i) std::this_thread::sleep_for(1ms);
    t.server->Shutdown(std::chrono::steady_clock::now() + 1s);
    stop = true;
    scraper.join();
    EXPECT_GE(scrapes.load(), 3);
  }
}

TEST(MetricsTest, AnAddressInUseIsAClearError) {
  ServerConfig config = TestConfig();
  config.metrics_listen = "127.0.0.1:0";
  TestServer first = StartServer(config);
  ASSERT_TRUE(first.server);
  config.metrics_listen = "127.0.0.1:" + std::to_string(first.server->metrics_port());
  StatusOr<std::unique_ptr<Server>> second = Server::Start(config, {});
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(second.status().message().find("--metrics-listen"), std::string::npos);
}

}  // namespace
}  // namespace voxel::server::testing
