#include "server/server_config.h"

#include <map>

#include <gtest/gtest.h>

namespace voxel::server {
namespace {

EnvLookup FakeEnv(std::map<std::string, std::string> vars) {
  return [vars = std::move(vars)](const std::string& name) -> std::optional<std::string> {
    auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
}

TEST(ServerConfigTest, DefaultsWithoutFlagsOrEnvironment) {
  StatusOr<ServerConfig> config = ParseServerConfig({}, FakeEnv({}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->listen, "0.0.0.0:50051");
  EXPECT_EQ(config->max_upload_bytes, uint64_t(256) << 20);
  EXPECT_EQ(config->log_format, LogFormat::kText);
  EXPECT_EQ(config->backend.kind, gpu::BackendKind::kAuto);
}

TEST(ServerConfigTest, FlagsInBothSpellingsAndSizeSuffixes) {
  StatusOr<ServerConfig> config = ParseServerConfig(
      {"--listen=127.0.0.1:0", "--workers", "3", "--queue-capacity=0", "--max-upload-bytes", "8M",
       "--memory-budget-bytes=2G", "--backend", "cpu", "--log-format=json", "--log-level", "warn",
       "--drain-timeout-ms=250", "--port-file", "/tmp/p", "--max-resolution=512"},
      FakeEnv({}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->listen, "127.0.0.1:0");
  EXPECT_EQ(config->workers, 3u);
  EXPECT_EQ(config->queue_capacity, 0u);
  EXPECT_EQ(config->max_upload_bytes, uint64_t(8) << 20);
  EXPECT_EQ(config->memory_budget_bytes, uint64_t(2) << 30);
  EXPECT_EQ(config->backend.kind, gpu::BackendKind::kCpu);
  EXPECT_EQ(config->log_format, LogFormat::kJson);
  EXPECT_EQ(config->log_level, "warn");
  EXPECT_EQ(config->drain_timeout, std::chrono::milliseconds(250));
  EXPECT_EQ(config->port_file, "/tmp/p");
  EXPECT_EQ(config->max_resolution, 512u);
}

TEST(ServerConfigTest, TlsAndTokenFilesFromFlagsAndEnvironment) {
  StatusOr<ServerConfig> config = ParseServerConfig(
      {"--tls-cert", "/certs/tls.crt", "--tls-key=/certs/tls.key"},
      FakeEnv({{"VOXELIZER_TLS_CLIENT_CA", "/certs/ca.crt"},
               {"VOXELIZER_AUTH_TOKEN_FILE", "/secrets/tokens"}}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->tls.cert, "/certs/tls.crt");
  EXPECT_EQ(config->tls.key, "/certs/tls.key");
  EXPECT_EQ(config->tls.client_ca, "/certs/ca.crt");
  EXPECT_TRUE(config->tls.enabled());
  EXPECT_EQ(config->auth_token_file, "/secrets/tokens");
  StatusOr<ServerConfig> plain = ParseServerConfig({}, FakeEnv({}));
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(plain->tls.enabled());
  EXPECT_TRUE(plain->auth_token_file.empty());
  EXPECT_FALSE(ParseServerConfig({"--tls-cert="}, FakeEnv({})).ok()) << "an empty path";

  EXPECT_EQ(plain->tls.reload_seconds, 60u);
  StatusOr<ServerConfig> reload = ParseServerConfig(
      {"--tls-reload-seconds", "0"}, FakeEnv({{"VOXELIZER_TLS_RELOAD_SECONDS", "5"}}));
  ASSERT_TRUE(reload.ok()) << reload.status().ToString();
  EXPECT_EQ(reload->tls.reload_seconds, 0u) << "the flag wins over the environment";
  StatusOr<ServerConfig> too_slow = ParseServerConfig({"--tls-reload-seconds=86401"}, FakeEnv({}));
  ASSERT_FALSE(too_slow.ok());
  EXPECT_NE(too_slow.status().message().find("--tls-reload-seconds"), std::string::npos)
      << too_slow.status().message();
}

TEST(ServerConfigTest, EnvironmentOverridesDefaultsAndFlagsOverrideEnvironment) {
  StatusOr<ServerConfig> config = ParseServerConfig(
      {"--workers=5"}, FakeEnv({{"VOXELIZER_WORKERS", "2"}, {"VOXELIZER_QUEUE_CAPACITY", "7"},
                                {"VOXELIZER_LOG_FORMAT", "json"}}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->workers, 5u);
  EXPECT_EQ(config->queue_capacity, 7u);
  EXPECT_EQ(config->log_format, LogFormat::kJson);
}

TEST(ServerConfigTest, BadValuesNameTheFlagOrVariable) {
  struct Case {
    std::vector<std::string> args;
    std::map<std::string, std::string> env;
    std::string named;
  };
  const std::vector<Case> cases = {
      {{"--workers=0"}, {}, "--workers"},
      {{"--workers"}, {}, "--workers: needs a value"},
      {{"--backend=vulkan"}, {}, "--backend"},
      {{"--max-upload-bytes=12Q"}, {}, "--max-upload-bytes"},
      {{"--log-format=xml"}, {}, "--log-format"},
      {{"--listen=nowhere"}, {}, "--listen"},
      {{"--frobnicate"}, {}, "unknown flag '--frobnicate'"},
      {{"stray"}, {}, "unexpected argument 'stray'"},
      {{}, {{"VOXELIZER_WORKERS", "many"}}, "VOXELIZER_WORKERS"},
  };
  for (const Case& c : cases) {
    StatusOr<ServerConfig> config = ParseServerConfig(c.args, FakeEnv(c.env));
    ASSERT_FALSE(config.ok()) << c.named;
    EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(config.status().message().find(c.named), std::string::npos)
        << config.status().message();
  }
}

TEST(ServerConfigTest, HelpStopsParsing) {
  StatusOr<ServerConfig> config = ParseServerConfig({"--help", "--bogus"}, FakeEnv({}));
  ASSERT_TRUE(config.ok());
  EXPECT_TRUE(config->help);
}

}  // namespace
}  // namespace voxel::server
