#include "client/load/load_options.h"

#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace voxel::client {
namespace {

ParsedLoadCli Parse(std::initializer_list<const char*> args) {
  std::vector<const char*> argv = {"voxelize-load"};
  argv.insert(argv.end(), args.begin(), args.end());
  return ParseLoadCli(int(argv.size()), argv.data());
}

// `args` after a valid --target and mesh; the error it must give.
void ExpectUsageError(std::vector<const char*> args, const std::string& expected) {
  std::vector<const char*> argv = {"voxelize-load", "--target", "h:1", "mesh.obj"};
  argv.insert(argv.end(), args.begin(), args.end());
  ParsedLoadCli p = ParseLoadCli(int(argv.size()), argv.data());
  EXPECT_FALSE(p.options) << "accepted, expected: " << expected;
  EXPECT_NE(p.error.find(expected), std::string::npos) << p.error;
}

TEST(LoadOptionsTest, DefaultsAreAHundredClosedLoopCallsAtResolution128) {
  ParsedLoadCli p = Parse({"--target", "localhost:50051", "mesh.obj"});
  ASSERT_TRUE(p.options) << p.error;
  const LoadOptions& o = *p.options;
  EXPECT_EQ(o.plan.targets, std::vector<std::string>{"localhost:50051"});
  EXPECT_EQ(o.inputs, std::vector<std::string>{"mesh.obj"});
  EXPECT_EQ(o.plan.concurrency, 4u);
  EXPECT_EQ(o.plan.connections, 1u);
  EXPECT_EQ(o.plan.total, 100u);
  EXPECT_EQ(o.plan.duration.count(), 0);
  EXPECT_EQ(o.plan.rps, 0.0);
  EXPECT_EQ(o.plan.resolutions, std::vector<uint32_t>{128});
  EXPECT_EQ(o.plan.deadline.count(), 0);
  EXPECT_EQ(o.plan.job.engine.method, gpu::Method::kGrouped);
  EXPECT_EQ(o.plan.job.engine.mode, gpu::Mode::kSolid);
  EXPECT_EQ(o.plan.invalid_fraction, 0.0);
  EXPECT_EQ(o.format, "text");
  EXPECT_EQ(o.max_error_rate, 0.0);
  EXPECT_FALSE(o.help);
  EXPECT_FALSE(o.security.tls);
  EXPECT_TRUE(o.security.token_file.empty());
}

TEST(LoadOptionsTest, EveryFlagInBothSpellings) {
  ParsedLoadCli p = Parse({"--target=a:1,b:2", "meshes/", "--target", "c:3", "-c", "8", "--total=40",
                           "-r", "32,048", "--deadline", "30s", "--method=x", "--mode", "surface",
                           "--format", "json", "--max-error-rate=0.01", "--invalid-fraction", "0.25",
                           "--rps", "12.5", "--connections=3", "spot.obj"});
  ASSERT_TRUE(p.options) << p.error;
  const LoadOptions& o = *p.options;
  EXPECT_EQ(o.plan.targets, (std::vector<std::string>{"a:1", "b:2", "c:3"})) << "--target adds up";
  EXPECT_EQ(o.inputs, (std::vector<std::string>{"meshes/", "spot.obj"}));
  EXPECT_EQ(o.plan.concurrency, 8u);
  EXPECT_EQ(o.plan.total, 40u);
  EXPECT_EQ(o.plan.resolutions, (std::vector<uint32_t>{32, 48})) << "decimal, not octal";
  EXPECT_EQ(o.plan.deadline.count(), 30000);
  EXPECT_EQ(o.plan.job.engine.method, gpu::Method::kAxisX);
  EXPECT_EQ(o.plan.job.engine.mode, gpu::Mode::kSurface);
  EXPECT_EQ(o.format, "json");
  EXPECT_DOUBLE_EQ(o.max_error_rate, 0.01);
  EXPECT_DOUBLE_EQ(o.plan.invalid_fraction, 0.25);
  EXPECT_DOUBLE_EQ(o.plan.rps, 12.5);
  EXPECT_EQ(o.plan.connections, 3u);
}

TEST(LoadOptionsTest, TheDeployJobsFlagsParse) {
  // deploy/k8s/load-test/job.yaml's arguments.
  ParsedLoadCli p = Parse({"--target=dns:///voxelizer-headless:50051", "--concurrency=16", "--duration=2m",
                           "--resolution=128,256", "--format=json", "--max-error-rate=0.01", "spot.obj"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_EQ(p.options->plan.concurrency, 16u);
  EXPECT_EQ(p.options->plan.duration.count(), 120000);
  EXPECT_EQ(p.options->plan.total, 0u) << "a duration, no count";
  EXPECT_EQ(p.options->plan.resolutions, (std::vector<uint32_t>{128, 256}));
}

TEST(LoadOptionsTest, TotalAndDurationExcludeEachOther) {
  ParsedLoadCli total = Parse({"--target", "h:1", "-n", "7", "m.obj"});
  ASSERT_TRUE(total.options) << total.error;
  EXPECT_EQ(total.options->plan.total, 7u);
  EXPECT_EQ(total.options->plan.duration.count(), 0);
  ParsedLoadCli duration = Parse({"--target", "h:1", "-z", "250ms", "m.obj"});
  ASSERT_TRUE(duration.options) << duration.error;
  EXPECT_EQ(duration.options->plan.total, 0u);
  EXPECT_EQ(duration.options->plan.duration.count(), 250);
  ExpectUsageError({"-n", "5", "-z", "10s"}, "give --total or --duration, not both");
  ExpectUsageError({"--duration", "10s", "--total", "100"}, "give --total or --duration, not both");
}

TEST(LoadOptionsTest, ResolutionListsReplaceEachOtherAndRefuseBadItems) {
  ParsedLoadCli p = Parse({"--target", "h:1", "-r", "64,128", "-r", "16,24,32", "m.obj"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_EQ(p.options->plan.resolutions, (std::vector<uint32_t>{16, 24, 32}));
  for (const char* bad : {"0", "64,,128", "64,", ",64", "", "64,x", "1048577", "-8", "1e3"})
    ExpectUsageError({"-r", bad}, "--resolution: needs positive integers, e.g. 128 or 64,128,256");
}

TEST(LoadOptionsTest, TargetsAndMeshesAreRequired) {
  ParsedLoadCli no_target = Parse({"m.obj"});
  EXPECT_FALSE(no_target.options);
  EXPECT_EQ(no_target.error, "--target is required");
  ParsedLoadCli no_mesh = Parse({"--target", "h:1"});
  EXPECT_FALSE(no_mesh.options);
  EXPECT_EQ(no_mesh.error, "at least one mesh is required");
  for (const char* bad : {"", "a,,b", "a,", ","}) ExpectUsageError({"--target", bad}, "--target: needs gRPC targets");
  ExpectUsageError({"--target"}, "--target: needs gRPC targets");
  ExpectUsageError({"--target=", "-c", "2"}, "--target: needs gRPC targets");
}

TEST(LoadOptionsTest, BadValuesNameTheFlagAndWhatItNeeds) {
  const std::vector<std::pair<std::vector<const char*>, std::string>> cases = {
      {{"-c", "0"}, "--concurrency: needs an integer in 1..4096"},
      {{"-c", "4097"}, "--concurrency: needs an integer in 1..4096"},
      {{"--concurrency=4x"}, "--concurrency: needs an integer in 1..4096"},
      {{"-n", "0"}, "--total: needs a positive integer"},
      {{"-n", "1099511627777"}, "--total: needs a positive integer"},
      {{"-z", "0s"}, "--duration: needs a duration such as 10s or 5m"},
      {{"-z", "10"}, ""},  // plain seconds are fine
      {{"-z", "inf"}, "--duration: needs a duration such as 10s or 5m"},
      {{"--deadline", "soon"}, "--deadline: needs a duration such as 30s"},
      {{"--rps", "-1"}, "--rps: needs a non-negative number"},
      {{"--rps", "1e999"}, "--rps: needs a non-negative number"},
      {{"--connections", "1025"}, "--connections: needs an integer in 1..1024"},
      {{"--method", "magic"}, "--method: must be grouped, traditional, x, y or z"},
      {{"--mode", "hollow"}, "--mode: must be solid, surface or solid+surface"},
      {{"--format", "xml"}, "--format: must be text, json or csv"},
      {{"--max-error-rate", "2"}, "--max-error-rate: needs a fraction in 0..1"},
      {{"-c"}, "--concurrency: needs a value"},
      {{"--frobnicate"}, "unknown argument '--frobnicate'"},
      {{"-q"}, "unknown argument '-q'"},
  };
  for (const auto& [args, expected] : cases) {
    if (expected.empty()) {
      std::vector<const char*> argv = {"voxelize-load", "--target", "h:1", "mesh.obj"};
      argv.insert(argv.end(), args.begin(), args.end());
      EXPECT_TRUE(ParseLoadCli(int(argv.size()), argv.data()).options) << args[0] << " " << args[1];
      continue;
    }
    ExpectUsageError(args, expected);
  }
}

TEST(LoadOptionsTest, InvalidFractionIsAFractionInZeroToOne) {
  for (const auto& [text, fraction] : std::vector<std::pair<const char*, double>>{{"0", 0.0}, {"1", 1.0}, {"0.5", 0.5}}) {
    ParsedLoadCli p = Parse({"--target", "h:1", "--invalid-fraction", text, "m.obj"});
    ASSERT_TRUE(p.options) << text << ": " << p.error;
    EXPECT_EQ(p.options->plan.invalid_fraction, fraction);
  }
  for (const char* bad : {"1.5", "-0.1", "nan", "inf", "half", ""})
    ExpectUsageError({"--invalid-fraction", bad}, "--invalid-fraction: needs a fraction in 0..1");
}

TEST(LoadOptionsTest, SecurityFlagsAreTheSameAsVoxelizes) {
  ParsedLoadCli p = Parse({"--target", "h:1", "m.obj", "--tls-ca", "ca.pem", "--tls-cert=c.pem", "--tls-key",
                           "c.key", "--tls-server-name", "voxelizer", "--auth-token-file", "tokens"});
  ASSERT_TRUE(p.options) << p.error;
  const ChannelSecurity& s = p.options->security;
  EXPECT_TRUE(s.tls) << "implied by --tls-ca";
  EXPECT_EQ(s.ca_file, "ca.pem");
  EXPECT_EQ(s.cert_file, "c.pem");
  EXPECT_EQ(s.key_file, "c.key");
  EXPECT_EQ(s.server_name, "voxelizer");
  EXPECT_EQ(s.token_file, "tokens");

  ParsedLoadCli tls = Parse({"--target", "h:1", "--tls", "m.obj"});
  ASSERT_TRUE(tls.options) << tls.error;
  EXPECT_TRUE(tls.options->security.tls);
  EXPECT_TRUE(tls.options->security.ca_file.empty());
  ParsedLoadCli token = Parse({"--target", "h:1", "--auth-token-file", "t", "m.obj"});
  ASSERT_TRUE(token.options) << token.error;
  EXPECT_FALSE(token.options->security.tls) << "a token alone does not switch TLS on";

  ExpectUsageError({"--tls-cert", "c.pem"}, "--tls-cert and --tls-key go together");
  ExpectUsageError({"--tls-ca="}, "--tls-ca: needs a file path");
  ExpectUsageError({"--auth-token-file"}, "--auth-token-file: needs a file path");
  ExpectUsageError({"--tls=1"}, "--tls: takes no value");
}

TEST(LoadOptionsTest, HelpNeedsNothingElseAndListsEveryFlag) {
  ParsedLoadCli p = Parse({"-h"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_TRUE(p.options->help);
  ParsedLoadCli later = Parse({"--target", "h:1", "--help", "-c", "0"});
  ASSERT_TRUE(later.options) << later.error;
  EXPECT_TRUE(later.options->help);

  // tests/deploy/check_manifests.py reads flags from lines "  -c, --concurrency N" or "  --rps R".
  const std::string usage = kLoadUsage;
  for (const char* line : {"\n  -c, --concurrency N ", "\n  -n, --total N ", "\n  -z, --duration D ",
                           "\n  -r, --resolution R[,R...]\n", "\n  -h, --help "})
    EXPECT_NE(usage.find(line), std::string::npos) << line;
  for (const char* flag : {"--target", "--rps", "--connections", "--deadline", "--method", "--mode",
                           "--invalid-fraction", "--tls", "--tls-ca", "--tls-cert", "--tls-key",
                           "--tls-server-name", "--auth-token-file", "--format", "--max-error-rate"})
    EXPECT_NE(usage.find("\n  " + std::string(flag) + " "), std::string::npos) << flag;
}

}  // namespace
}  // namespace voxel::client
