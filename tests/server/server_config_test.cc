#include "server/server_config.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string_view>
#include <thread>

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

// A fresh directory under /tmp, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    char name[] = "/tmp/voxelizer-config-test-XXXXXX";
    path_ = mkdtemp(name);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string path = path_ + "/" + name;
    std::ofstream(path) << text;
    return path;
  }
  std::string Read(const std::string& name) const {
    std::ifstream in(path_ + "/" + name);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(ServerConfigFileTest, ReadsTomlStyleSettings) {
  TempDir dir;
  const std::string file = dir.Write("server.toml", R"(# voxelizer-server settings
listen = "127.0.0.1:7000"
workers = 3
queue_capacity = 5            # an underscore reads as a dash
max-upload-bytes = "8M"
memory-budget-bytes = 2G
log-level = 'debug'
log-format = "json"
backend = "cpu"
drain-timeout-ms = 250
tls-cert = "/certs/tls.crt"
)");
  StatusOr<ServerConfig> config = ParseServerConfig({"--config", file}, FakeEnv({}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->listen, "127.0.0.1:7000");
  EXPECT_EQ(config->workers, 3u);
  EXPECT_EQ(config->queue_capacity, 5u);
  EXPECT_EQ(config->max_upload_bytes, uint64_t(8) << 20);
  EXPECT_EQ(config->memory_budget_bytes, uint64_t(2) << 30);
  EXPECT_EQ(config->log_level, "debug");
  EXPECT_EQ(config->log_format, LogFormat::kJson);
  EXPECT_EQ(config->backend.kind, gpu::BackendKind::kCpu);
  EXPECT_EQ(config->drain_timeout, std::chrono::milliseconds(250));
  EXPECT_EQ(config->tls.cert, "/certs/tls.crt");
  EXPECT_EQ(config->config_file, file);
  EXPECT_EQ(config->max_resolution, 4096u) << "what the file leaves out keeps its default";
}

TEST(ServerConfigFileTest, LayersAreDefaultsThenFileThenEnvironmentThenFlags) {
  TempDir dir;
  const std::string file = dir.Write("server.toml",
                                     "workers = 3\nqueue-capacity = 5\nlog-level = \"debug\"\n");
  StatusOr<ServerConfig> config = ParseServerConfig(
      {"--log-level=warn", "--config", file},
      FakeEnv({{"VOXELIZER_QUEUE_CAPACITY", "6"}, {"VOXELIZER_LOG_LEVEL", "error"}}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->max_resolution, 4096u) << "default: set nowhere";
  EXPECT_EQ(config->workers, 3u) << "the file over the default";
  EXPECT_EQ(config->queue_capacity, 6u) << "the environment over the file";
  EXPECT_EQ(config->log_level, "warn") << "the flag over the environment and the file";
}

TEST(ServerConfigFileTest, EnvironmentCanNameTheFileAndTheFlagWins) {
  TempDir dir;
  const std::string from_env = dir.Write("env.toml", "workers = 4\n");
  const std::string from_flag = dir.Write("flag.toml", "workers = 5\n");
  StatusOr<ServerConfig> config =
      ParseServerConfig({}, FakeEnv({{"VOXELIZER_CONFIG", from_env}}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->workers, 4u);
  EXPECT_EQ(config->config_file, from_env);
  config = ParseServerConfig({"--config=" + from_flag}, FakeEnv({{"VOXELIZER_CONFIG", from_env}}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->workers, 5u);
  EXPECT_EQ(config->config_file, from_flag);
}

TEST(ServerConfigFileTest, BadFilesNameTheFileAndTheKey) {
  TempDir dir;
  struct Case {
    std::string text;
    std::vector<std::string> named;  // all in the message
  };
  const std::vector<Case> cases = {
      {"workerz = 3\n", {"bad.toml", "unknown key 'workerz'"}},
      {"workers = many\n", {"bad.toml", "workers: needs an integer in [1, 256], got 'many'"}},
      {"max-upload-bytes = \"12Q\"\n", {"bad.toml", "max-upload-bytes: needs an integer"}},
      {"log-format = \"xml\"\n", {"bad.toml", "log-format: must be text or json, got 'xml'"}},
      {"listen = \"nowhere\"\n", {"bad.toml", "listen: needs host:port"}},
      {"[tls]\ncert = \"/c.pem\"\n", {"bad.toml", "unknown key 'tls.cert'"}},
      {"config = \"other.toml\"\n", {"bad.toml", "config: only on the command line"}},
      {"print-config = true\n", {"bad.toml", "print-config: only on the command line"}},
      {"workers = [1, 2]\n", {"bad.toml", "workers: needs one value"}},
      {"workers = 1\nlisten = \"0.0.0.0:1\"\nworkers = 2\n", {"bad.toml", "workers: set twice"}},
      {"tls-key = \"\"\n", {"bad.toml", "tls-key: needs a file path"}},
  };
  for (const Case& c : cases) {
    const std::string file = dir.Write("bad.toml", c.text);
    StatusOr<ServerConfig> config = ParseServerConfig({"--config", file}, FakeEnv({}));
    ASSERT_FALSE(config.ok()) << c.text;
    EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument) << c.text;
    for (const std::string& named : c.named)
      EXPECT_NE(config.status().message().find(named), std::string::npos)
          << c.text << " -> " << config.status().message();
  }

  const std::string missing = dir.path() + "/missing.toml";
  StatusOr<ServerConfig> config = ParseServerConfig({"--config", missing}, FakeEnv({}));
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(config.status().message().find("--config: cannot read config file '" + missing + "'"),
            std::string::npos)
      << config.status().message();
  config = ParseServerConfig({}, FakeEnv({{"VOXELIZER_CONFIG", missing}}));
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.status().message().find("VOXELIZER_CONFIG"), std::string::npos)
      << config.status().message();
}

TEST(ServerConfigFileTest, EveryLayerIsCheckedEvenWhereALaterOneOverridesIt) {
  TempDir dir;
  const std::string file = dir.Write("server.toml", "workers = 0\n");
  StatusOr<ServerConfig> config = ParseServerConfig({"--config", file, "--workers=3"}, FakeEnv({}));
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.status().message().find("server.toml: workers"), std::string::npos)
      << config.status().message();
  config = ParseServerConfig({"--workers=3"}, FakeEnv({{"VOXELIZER_WORKERS", "0"}}));
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.status().message().find("VOXELIZER_WORKERS: needs an integer"),
            std::string::npos)
      << config.status().message();
  EXPECT_EQ(config.status().message().find("--workers"), std::string::npos)
      << "names the variable, not the flag: " << config.status().message();
}

// Every field ParseServerConfig sets, for comparing two configs.
std::string Fields(const ServerConfig& c) {
  std::ostringstream out;
  out << c.listen << " " << c.workers << " " << c.queue_capacity << " " << int(c.backend.kind)
      << " " << c.backend.egl_device << " " << c.backend.cpu_threads << " " << c.warmup_resolution
      << " " << c.max_upload_bytes << " "
      << c.max_resolution << " " << c.max_voxels << " " << c.max_triangles << " "
      << c.memory_budget_bytes << " " << c.drain_timeout.count() << " " << c.log_level << " "
      << int(c.log_format) << " " << c.port_file << " " << c.metrics_listen << " " << c.tls.cert
      << " " << c.tls.key << " " << c.tls.client_ca << " " << c.tls.reload_seconds << " "
      << c.auth_token_file;
  return out.str();
}

TEST(ServerConfigFileTest, PrintedSettingsReadBackToTheSameConfig) {
  TempDir dir;
  StatusOr<ServerConfig> defaults = ParseServerConfig({}, FakeEnv({}));
  ASSERT_TRUE(defaults.ok());
  StatusOr<ServerConfig> custom = ParseServerConfig(
      {"--listen=127.0.0.1:0", "--workers=7", "--queue-capacity=0", "--backend=gl",
       "--egl-device=1", "--cpu-threads=3", "--warmup-resolution=0", "--max-upload-bytes=1000",
       "--max-resolution=512",
       "--max-voxels=123456789", "--max-triangles=42", "--memory-budget-bytes=3M",
       "--drain-timeout-ms=0", "--log-level=trace", "--log-format=json", "--port-file=/tmp/p",
       "--metrics-listen=0.0.0.0:9090", "--tls-cert=/c.pem", "--tls-key=/k.pem",
       "--tls-client-ca=/ca.pem", "--tls-reload-seconds=0", "--auth-token-file=/tokens"},
      FakeEnv({}));
  ASSERT_TRUE(custom.ok()) << custom.status().ToString();
  for (const ServerConfig& original : {defaults.value(), custom.value()}) {
    const std::string text = FormatServerConfig(original);
    const std::string file = dir.Write("printed.toml", text);
    StatusOr<ServerConfig> read = ParseServerConfig({"--config", file}, FakeEnv({}));
    ASSERT_TRUE(read.ok()) << read.status().ToString() << "\n" << text;
    EXPECT_EQ(Fields(read.value()), Fields(original)) << text;
  }
  EXPECT_NE(FormatServerConfig(custom.value()).find("memory-budget-bytes = \"3M\"\n"),
            std::string::npos);
  EXPECT_NE(FormatServerConfig(defaults.value()).find("# tls-cert (unset)\n"), std::string::npos);
}

TEST(ServerConfigTest, NumbersAreDecimalDigitsAndSizesTakeBinarySuffixes) {
  for (const char* bad : {"-1", "+3", " 3", "3 ", "0x2", "3.0", "1K", "", "99999999999999999999"}) {
    EXPECT_FALSE(ParseServerConfig({std::string("--workers=") + bad}, FakeEnv({})).ok()) << bad;
    EXPECT_FALSE(ParseServerConfig({}, FakeEnv({{"VOXELIZER_WORKERS", bad}})).ok()) << bad;
  }
  for (const char* bad : {"-1", "K", "1KB", "1T", "0", "0x10", "17179869184G"})
    EXPECT_FALSE(ParseServerConfig({std::string("--max-upload-bytes=") + bad}, FakeEnv({})).ok())
        << bad;
  StatusOr<ServerConfig> config = ParseServerConfig(
      {"--workers=010", "--max-upload-bytes=1k", "--memory-budget-bytes", "3g", "--max-voxels=1"},
      FakeEnv({}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->workers, 10u) << "decimal, not octal";
  EXPECT_EQ(config->max_upload_bytes, 1024u);
  EXPECT_EQ(config->memory_budget_bytes, uint64_t(3) << 30);
  EXPECT_EQ(config->max_voxels, 1u);
}

TEST(ServerConfigTest, ErrorMessagesSayWhatIsAccepted) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--tls-reload-seconds=999999",
       "--tls-reload-seconds: needs seconds in [0, 86400], got '999999'"},
      {"--drain-timeout-ms=soon",
       "--drain-timeout-ms: needs milliseconds in [0, 86400000], got 'soon'"},
      {"--max-upload-bytes=12Q",
       "--max-upload-bytes: needs an integer >= 1 (K/M/G suffix allowed), got '12Q'"},
      {"--max-voxels=0", "--max-voxels: needs an integer >= 1, got '0'"},
      {"--max-resolution=65536", "--max-resolution: needs an integer in [1, 65535], got '65536'"},
      {"--cpu-threads=1025", "--cpu-threads: needs an integer in [0, 1024]"},
      {"--warmup-resolution=65536", "--warmup-resolution: needs an integer in [0, 65535]"},
      {"--backend=vulkan", "--backend: must be auto, gl or cpu, got 'vulkan'"},
      {"--log-level=loud", "--log-level: must be trace, debug, info, warn, error, critical or off"},
      {"--log-format=xml", "--log-format: must be text or json, got 'xml'"},
      {"--metrics-listen=9090", "--metrics-listen: needs host:port, got '9090'"},
  };
  for (const auto& [flag, message] : cases) {
    StatusOr<ServerConfig> config = ParseServerConfig({flag}, FakeEnv({}));
    ASSERT_FALSE(config.ok()) << flag;
    EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(config.status().message().find(message), std::string::npos)
        << flag << " -> " << config.status().message();
  }
}

TEST(ServerConfigTest, EglDeviceTakesAllAndListsOfDistinctIndices) {
  for (const char* device : {"auto", "hardware", "software", "1", "all", "0,2", "3,1,0"}) {
    StatusOr<ServerConfig> config = ParseServerConfig({"--egl-device", device}, FakeEnv({}));
    ASSERT_TRUE(config.ok()) << device << ": " << config.status().ToString();
    EXPECT_EQ(config->backend.egl_device, device);
  }
  StatusOr<ServerConfig> env = ParseServerConfig({}, FakeEnv({{"VOXELIZER_EGL_DEVICE", "all"}}));
  ASSERT_TRUE(env.ok()) << env.status().ToString();
  EXPECT_EQ(env->backend.egl_device, "all");
}

TEST(ServerConfigTest, BadEglDeviceListsNameTheFlagAndWhatIsWrong) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--egl-device=0,x"}, "--egl-device: 'x' is not a device index"},
      {{"--egl-device="}, "--egl-device: needs a value"},
      {{"--egl-device=0,,2"}, "--egl-device: '' is not a device index"},
      {{"--egl-device=1,1"}, "--egl-device: device 1 is listed twice in '1,1'"},
      {{"--egl-device=gpu0"}, "--egl-device: 'gpu0' is not a device index"},
  };
  for (const auto& [args, message] : cases) {
    StatusOr<ServerConfig> config = ParseServerConfig(args, FakeEnv({}));
    ASSERT_FALSE(config.ok()) << args[0];
    EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(config.status().message().find(message), std::string::npos)
        << args[0] << " -> " << config.status().message();
  }
  for (const auto& [value, message] : std::vector<std::pair<std::string, std::string>>{
           {"0,0", "device 0 is listed twice in '0,0'"},
           {"", "empty; expected auto, hardware, software, all, an index or distinct indices"}}) {
    StatusOr<ServerConfig> env = ParseServerConfig({}, FakeEnv({{"VOXELIZER_EGL_DEVICE", value}}));
    ASSERT_FALSE(env.ok()) << "'" << value << "'";
    EXPECT_NE(env.status().message().find("VOXELIZER_EGL_DEVICE"), std::string::npos)
        << env.status().message();
    EXPECT_NE(env.status().message().find(message), std::string::npos) << env.status().message();
  }
}

TEST(ServerConfigTest, LastOfARepeatedFlagWins) {
  StatusOr<ServerConfig> config =
      ParseServerConfig({"--workers=2", "--workers", "5", "--log-level=warn", "--log-level=error"},
                        FakeEnv({}));
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->workers, 5u);
  EXPECT_EQ(config->log_level, "error");
}

TEST(ServerConfigTest, UnknownFlagsAreNamedWithoutTheirValue) {
  StatusOr<ServerConfig> config = ParseServerConfig({"--workers=2", "--frobnicate=3"}, FakeEnv({}));
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.status().message().find("unknown flag '--frobnicate'"), std::string::npos)
      << config.status().message();
  config = ParseServerConfig({"-x"}, FakeEnv({}));
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.status().message().find("unknown flag '-x'"), std::string::npos)
      << config.status().message();
}

TEST(ServerConfigTest, HelpWinsOverOtherErrorsOnTheCommandLine) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--workers=0", "-h"}, {"stray", "--help"}, {"--help", "--workers"},
        {"--config=/nonexistent.toml", "--help"}}) {
    StatusOr<ServerConfig> config = ParseServerConfig(args, FakeEnv({{"VOXELIZER_WORKERS", "0"}}));
    ASSERT_TRUE(config.ok()) << args.front() << ": " << config.status().ToString();
    EXPECT_TRUE(config->help) << args.front();
  }
}

TEST(ServerConfigTest, UsageListsEveryFlagWithItsDefault) {
  const std::string usage = ServerUsage();
  const ServerConfig defaults;
  std::istringstream settings(FormatServerConfig(defaults));
  int listed = 0;
  for (std::string line; std::getline(settings, line);) {
    std::string key, value;
    if (const size_t eq = line.find(" = "); line[0] != '#' && eq != std::string::npos) {
      key = line.substr(0, eq);
      value = line.substr(eq + 3);
      if (value.front() == '"') value = value.substr(1, value.size() - 2);
    } else if (const size_t unset = line.find(" (unset)"); unset != std::string::npos) {
      key = line.substr(2, unset - 2);
    } else {
      continue;
    }
    ++listed;
    const size_t at = usage.find("\n  --" + key + " ");
    ASSERT_NE(at, std::string::npos) << key << "\n" << usage;
    if (!value.empty()) {
      const size_t next_flag = usage.find("\n  -", at + 1);
      EXPECT_NE(usage.substr(at, next_flag - at).find("(default " + value + ")"), std::string::npos)
          << key << " = " << value << "\n" << usage;
    }
  }
  EXPECT_EQ(listed, 28);
  for (const char* text : {"\n  -h, --help ", "\n  --config FILE ", "\n  --print-config ",
                           "VOXELIZER_<FLAG>", "each overriding the one before"})
    EXPECT_NE(usage.find(text), std::string::npos) << text << "\n" << usage;
}

// The real binary, with the test's environment less any VOXELIZER_* (the sanitizers' options,
// suppressions included, must reach it).
class ServerBinary {
 public:
  // Starts voxelizer-server with `args`, its stdout and stderr going to files in `dir`.
  ServerBinary(const TempDir& dir, std::vector<std::string> args) : dir_(dir) {
    args.insert(args.begin(), VOXELIZER_SERVER_BINARY);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<char*> envp;
    for (char** e = environ; *e != nullptr; ++e)
      if (std::string_view(*e).rfind("VOXELIZER_", 0) != 0) envp.push_back(*e);
    envp.push_back(nullptr);
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, 1, (dir.path() + "/stdout").c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&files, 2, (dir.path() + "/stderr").c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (posix_spawn(&pid_, argv[0], &files, nullptr, argv.data(), envp.data()) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&files);
  }
  ~ServerBinary() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool started() const { return pid_ > 0; }
  void Signal(int signal) const { kill(pid_, signal); }
  // The exit code, or -1 when it has not exited within `timeout` (or was killed by a signal).
  int Wait(std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (std::chrono::steady_clock::now() < deadline) {
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  std::string out() const { return dir_.Read("stdout"); }
  std::string err() const { return dir_.Read("stderr"); }

 private:
  const TempDir& dir_;
  pid_t pid_ = -1;
  bool exited_ = false;
};

TEST(ServerConfigBinaryTest, ServesWithTheSettingsOfAConfigFile) {
  TempDir dir;
  const std::string port_file = dir.path() + "/port";
  const std::string file = dir.Write("server.toml", "listen = \"127.0.0.1:0\"\nport-file = \"" +
                                                        port_file + "\"\nbackend = \"cpu\"\n"
                                                        "workers = 1\nlog-level = \"warn\"\n");
  ServerBinary server(dir, {"--config", file});
  ASSERT_TRUE(server.started());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!std::filesystem::exists(port_file) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(std::filesystem::exists(port_file))
      << "no port file within 30 s, so the file's listen and port-file were not used: "
      << server.err();
  EXPECT_GT(std::stoi(dir.Read("port")), 0);
  server.Signal(SIGTERM);
  EXPECT_EQ(server.Wait(std::chrono::seconds(30)), 0) << server.err();
}

TEST(ServerConfigBinaryTest, ExitCodesForPrintConfigHelpAndBadFiles) {
  TempDir dir;
  const std::string good = dir.Write("good.toml", "workers = 3\nmax-upload-bytes = \"8M\"\n");
  {
    ServerBinary run(dir, {"--config", good, "--print-config", "--queue-capacity=4"});
    ASSERT_EQ(run.Wait(std::chrono::seconds(30)), 0) << run.err();
    EXPECT_NE(run.out().find("\nworkers = 3\n"), std::string::npos) << run.out();
    EXPECT_NE(run.out().find("\nqueue-capacity = 4\n"), std::string::npos) << run.out();
    EXPECT_NE(run.out().find("\nmax-upload-bytes = \"8M\"\n"), std::string::npos) << run.out();
  }
  {
    ServerBinary run(dir, {"--help"});
    ASSERT_EQ(run.Wait(std::chrono::seconds(30)), 0) << run.err();
    EXPECT_NE(run.out().find("--config FILE"), std::string::npos) << run.out();
  }
  const std::string bad = dir.Write("bad.toml", "workers = 3\nqueue-capacity = lots\n");
  {
    ServerBinary run(dir, {"--config", bad});
    ASSERT_EQ(run.Wait(std::chrono::seconds(30)), 2) << run.err();
    EXPECT_NE(run.err().find("bad.toml: queue-capacity: needs an integer"), std::string::npos)
        << run.err();
  }
}

}  // namespace
}  // namespace voxel::server
