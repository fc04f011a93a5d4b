// --egl-device all and device lists through the server: GetServerInfo names each worker's EGL
// device, /metrics counts workers per device and jobs per worker, and a list naming a device
// EGL does not have stops the server from starting. Skips when no EGL device can be had.
#include <gtest/gtest.h>

#include "gpu/gl/egl_display.h"
#include "tests/server/metrics_scrape.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

ServerConfig GlConfig(const std::string& egl_device) {
  ServerConfig config = TestConfig(2);
  config.backend.kind = gpu::BackendKind::kGl;
  config.backend.egl_device = egl_device;
  config.metrics_listen = "127.0.0.1:0";
  return config;
}

TEST(EglDevicesGlTest, AllGivesEachWorkerADeviceThatServerInfoAndMetricsName) {
  const ServerConfig config = GlConfig("all");
  if (const std::string why = WhyServerCannotStart(config); !why.empty())
    GTEST_SKIP() << "no EGL device: " << why;
  StatusOr<std::vector<gpu::BackendOptions>> spread = gpu::WorkerBackendOptions(config.backend, 2);
  ASSERT_TRUE(spread.ok()) << spread.status().ToString();

  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  ASSERT_TRUE(t.client->Voxelize(EncodeDraco(TestSphere()), Resolution(32), 60s).ok());
  const v1::ServerInfo info = t.Info();
  ASSERT_EQ(info.devices_size(), 2);
  for (int i = 0; i < 2; ++i) {
    const std::string& device = info.devices(i);
    EXPECT_EQ(device.rfind("gl: ", 0), 0u) << device;
    const std::string suffix = " [egl device " + (*spread)[i].egl_device + "]";
    EXPECT_GE(device.size(), suffix.size());
    EXPECT_EQ(device.substr(device.size() - std::min(device.size(), suffix.size())), suffix) << device;
  }

  const std::string text = ScrapeMetrics(t.server->metrics_port());
  ASSERT_NE(text.find("200 OK"), std::string::npos) << text;
  const std::string first = "device=\"" + info.devices(0) + "\"";
  const bool shared = info.devices(0) == info.devices(1);  // one device for both (llvmpipe)
  EXPECT_NE(text.find("voxelizer_workers{" + first + "} " + (shared ? "2" : "1")), std::string::npos)
      << text;
  for (int i = 0; i < 2; ++i)
    EXPECT_NE(text.find("voxelizer_worker_jobs_total{device=\"" + info.devices(i) + "\",worker=\"" +
                        std::to_string(i) + "\"}"),
              std::string::npos)
        << text;
}

TEST(EglDevicesGlTest, AListNamingAMissingDeviceStopsTheStartNamingTheSetting) {
  StatusOr<std::vector<gpu::EglDeviceInfo>> devices = gpu::ListEglDevices();
  if (!devices.ok()) GTEST_SKIP() << devices.status().ToString();
  const std::string missing = std::to_string(devices->size());
  StatusOr<std::unique_ptr<Server>> server = Server::Start(GlConfig("0," + missing));
  ASSERT_FALSE(server.ok());
  EXPECT_EQ(server.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(server.status().message().find("egl_device: device " + missing), std::string::npos)
      << server.status().ToString();
}

}  // namespace
}  // namespace voxel::server::testing
