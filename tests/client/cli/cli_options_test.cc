#include "client/cli/cli_options.h"
#include "client/lib/job_settings.h"

#include <initializer_list>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace voxel::client {
namespace {

ParsedCli Parse(std::initializer_list<const char*> args) {
  std::vector<const char*> argv = {"voxelize"};
  argv.insert(argv.end(), args.begin(), args.end());
  return ParseCli(int(argv.size()), argv.data());
}

TEST(CliOptionsTest, OneInputWithSeveralOutputsTakesTheFormatsFromTheExtensions) {
  ParsedCli p = Parse({"a.obj", "-o", "a.binvox", "-o", "a.PNG", "-r", "64", "--server",
                       "dns:///voxelizer:50051", "--deadline", "2.5", "-j", "3"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_EQ(p.options->inputs, std::vector<std::string>{"a.obj"});
  ASSERT_EQ(p.options->formats.size(), 2u);
  EXPECT_EQ(p.options->formats[0], io::VolumeFormat::kBinvox);
  EXPECT_EQ(p.options->formats[1], io::VolumeFormat::kPng);
  EXPECT_TRUE(p.options->job.cubic) << "binvox needs a cubic grid";
  EXPECT_EQ(p.options->job.resolution, 64u);
  EXPECT_EQ(p.options->server, "dns:///voxelizer:50051");
  EXPECT_EQ(p.options->deadline.count(), 2500);
  EXPECT_EQ(p.options->jobs, 3u);
}

TEST(CliOptionsTest, OutDirWithFormatsAndEngineOptions) {
  ParsedCli p = Parse({"meshes/", "more.stl", "--out-dir", "out", "--format=nrrd,vox",
                       "--voxel-size", "0.01", "--bounds", "-1", "-2", "-3", "1", "2", "3",
                       "--method", "traditional", "--mode", "solid+surface", "--no-batching",
                       "--quantization-bits", "0", "--skip-existing", "--quiet"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_EQ(p.options->inputs.size(), 2u);
  EXPECT_EQ(p.options->formats, (std::vector<io::VolumeFormat>{io::VolumeFormat::kNrrd, io::VolumeFormat::kVox}));
  EXPECT_FALSE(p.options->job.cubic) << "neither format needs a cube";
  EXPECT_DOUBLE_EQ(p.options->job.voxel_size, 0.01);
  ASSERT_TRUE(p.options->job.bounds);
  EXPECT_EQ(p.options->job.bounds->min.y, -2.0);
  EXPECT_EQ(p.options->job.bounds->max.z, 3.0);
  EXPECT_EQ(p.options->job.engine.method, gpu::Method::kTraditional);
  EXPECT_EQ(p.options->job.engine.mode, gpu::Mode::kSolidAndSurface);
  EXPECT_FALSE(p.options->job.engine.batching);
  EXPECT_EQ(p.options->position_bits, 0);
  EXPECT_TRUE(p.options->skip_existing);
  EXPECT_TRUE(p.options->quiet);
  EXPECT_TRUE(p.options->server.empty()) << "local is the default";
}

TEST(CliOptionsTest, UsageErrorsNameTheProblem) {
  const std::vector<std::pair<std::vector<const char*>, std::string>> cases = {
      {{"a.obj", "-r", "8"}, "-o OUT"},
      {{"a.obj", "b.obj", "-o", "x.binvox", "-r", "8"}, "one input"},
      {{"a.obj", "-o", "x.binvox"}, "exactly one of -r"},
      {{"a.obj", "-o", "x.binvox", "-r", "8", "--voxel-size", "1"}, "exactly one of -r"},
      {{"a.obj", "-o", "x.stl", "-r", "8"}, ".stl"},
      {{"a.obj", "--out-dir", "o", "--format", "gif", "-r", "8"}, "gif"},
      {{"a.obj", "-o", "x.binvox", "-r", "0"}, "positive"},
      {{"a.obj", "-o", "x.binvox", "-r", "8", "--bounds", "0", "0", "0", "1", "1"}, "six numbers"},
      {{"a.obj", "-o", "x.binvox", "-r", "8", "--bounds", "0", "0", "0", "1", "-1", "1"}, "below"},
      {{"a.obj", "-o", "x.binvox", "-r", "8", "--method", "magic"}, "grouped"},
      {{"a.obj", "-o", "x.binvox", "-r", "8", "--quantization-bits", "31"}, "1..30"},
      {{"a.obj", "-o", "x.binvox", "-r", "8", "--jobs", "0"}, "1..256"},
      {{"a.obj", "-o", "x.binvox", "-r", "8", "--frobnicate"}, "--frobnicate"},
      {{"a.obj", "-o", "x.binvox", "-r", "8", "--quiet=yes"}, "takes no value"},
      {{"a.obj", "-o", "x.binvox", "-r"}, "needs a value"},
  };
  for (const auto& [args, expected] : cases) {
    std::vector<const char*> argv = {"voxelize"};
    argv.insert(argv.end(), args.begin(), args.end());
    ParsedCli p = ParseCli(int(argv.size()), argv.data());
    EXPECT_FALSE(p.options) << "accepted: " << expected;
    EXPECT_NE(p.error.find(expected), std::string::npos) << p.error;
  }
}

TEST(CliOptionsTest, SecurityFlagsImplyTlsAndPairCertificateWithKey) {
  ParsedCli p = Parse({"a.obj", "-o", "a.binvox", "-r", "8", "--server", "h:1", "--tls-ca", "ca.pem",
                       "--tls-cert=c.pem", "--tls-key", "c.key", "--tls-server-name", "voxelizer",
                       "--auth-token-file", "tokens"});
  ASSERT_TRUE(p.options) << p.error;
  const ChannelSecurity& s = p.options->security;
  EXPECT_TRUE(s.tls);
  EXPECT_EQ(s.ca_file, "ca.pem");
  EXPECT_EQ(s.cert_file, "c.pem");
  EXPECT_EQ(s.key_file, "c.key");
  EXPECT_EQ(s.server_name, "voxelizer");
  EXPECT_EQ(s.token_file, "tokens");

  ParsedCli plain = Parse({"--health", "h:1", "--tls"});
  ASSERT_TRUE(plain.options) << plain.error;
  EXPECT_TRUE(plain.options->security.tls);
  EXPECT_TRUE(plain.options->security.ca_file.empty()) << "system roots";
  ParsedCli token_only = Parse({"--health", "h:1", "--auth-token-file", "t"});
  ASSERT_TRUE(token_only.options) << token_only.error;
  EXPECT_FALSE(token_only.options->security.tls) << "a token alone does not switch TLS on";

  ParsedCli half = Parse({"--health", "h:1", "--tls-cert", "c.pem"});
  EXPECT_FALSE(half.options);
  EXPECT_NE(half.error.find("--tls-cert and --tls-key go together"), std::string::npos) << half.error;
  ParsedCli empty = Parse({"--health", "h:1", "--tls-ca="});
  EXPECT_FALSE(empty.options);
  EXPECT_NE(empty.error.find("--tls-ca: needs a file path"), std::string::npos) << empty.error;
}

TEST(CliOptionsTest, LoadCredentialsNamesTheFileItCannotUse) {
  ChannelSecurity s;
  s.tls = true;
  s.ca_file = "/nonexistent/ca.pem";
  StatusOr<ClientCredentials> missing = LoadCredentials(s);
  EXPECT_EQ(missing.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.status().message().find("--tls-ca /nonexistent/ca.pem: cannot be read"),
            std::string::npos) << missing.status().message();
  ChannelSecurity none;
  StatusOr<ClientCredentials> plaintext = LoadCredentials(none);
  ASSERT_TRUE(plaintext.ok());
  EXPECT_EQ(plaintext->channel, nullptr);
  EXPECT_TRUE(plaintext->bearer_token.empty());
}

TEST(CliOptionsTest, HelpNeedsNothingElse) {
  ParsedCli p = Parse({"--help"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_TRUE(p.options->help);
  EXPECT_NE(std::string(kCliUsage).find("--skip-existing"), std::string::npos);
}

TEST(JobSettingsTest, LabelsBecomeValidUtf8) {
  const JobSettings job;
  EXPECT_EQ(ToWireOptions(job, "models/caf\xc3\xa9.obj").label(), "models/caf\xc3\xa9.obj");
  // A Latin-1 file name, a lone continuation byte, a truncated sequence, an overlong '/', a
  // surrogate: each invalid byte becomes '?'.
  EXPECT_EQ(ToWireOptions(job, "caf\xe9.obj").label(), "caf?.obj");
  EXPECT_EQ(ToWireOptions(job, "a\x80" "b").label(), "a?b");
  EXPECT_EQ(ToWireOptions(job, "end\xe2\x82").label(), "end??");
  EXPECT_EQ(ToWireOptions(job, "\xc0\xaf").label(), "??");
  EXPECT_EQ(ToWireOptions(job, "\xed\xa0\x80").label(), "???");
  EXPECT_EQ(ToWireOptions(job, "\xf0\x9f\x90\xae cow").label(), "\xf0\x9f\x90\xae cow");
}

}  // namespace
}  // namespace voxel::client
