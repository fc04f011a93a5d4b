#include "client/cli/cli_options.h"
#include "client/lib/job_settings.h"

#include <initializer_list>
#include <string>
#include <tuple>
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

// Each case's arguments (after `prefix`) are a usage error whose message holds its text.
void ExpectRefused(const std::vector<const char*>& prefix,
                   const std::vector<std::pair<std::vector<const char*>, std::string>>& cases) {
  for (const auto& [args, expected] : cases) {
    std::vector<const char*> argv = {"voxelize"};
    argv.insert(argv.end(), prefix.begin(), prefix.end());
    argv.insert(argv.end(), args.begin(), args.end());
    ParsedCli p = ParseCli(int(argv.size()), argv.data());
    EXPECT_FALSE(p.options) << "accepted: " << expected;
    EXPECT_NE(p.error.find(expected), std::string::npos) << p.error;
  }
}

TEST(CliOptionsTest, ValuesComeAsSeparateOrEqualsArgumentsAndTheLastOneWins) {
  ParsedCli p = Parse({"a.obj", "--out-dir=o", "--format", "png", "--format=raw,vox", "-r", "8",
                       "--resolution=16", "-j4", "--jobs", "5", "--padding", "007", "--retries=0",
                       "--deadline=250ms", "--quantization-bits", "auto", "--backend", "cpu",
                       "--egl-device", "software", "--vote", "plain", "--grouping", "components",
                       "--cubic", "--stats"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_EQ(p.options->formats, (std::vector<io::VolumeFormat>{io::VolumeFormat::kRaw, io::VolumeFormat::kVox}))
      << "a later --format replaces the list";
  EXPECT_EQ(p.options->job.resolution, 16u);
  EXPECT_EQ(p.options->jobs, 5u);
  EXPECT_EQ(p.options->job.padding, 7u) << "decimal, not octal";
  EXPECT_EQ(p.options->retries, 0);
  EXPECT_EQ(p.options->deadline.count(), 250);
  EXPECT_EQ(p.options->position_bits, -1) << "auto";
  EXPECT_EQ(p.options->backend.kind, gpu::BackendKind::kCpu);
  EXPECT_EQ(p.options->backend.egl_device, "software");
  EXPECT_EQ(p.options->job.engine.vote, gpu::Vote::kPlain);
  EXPECT_EQ(p.options->job.engine.grouping, gpu::Grouping::kComponents);
  EXPECT_TRUE(p.options->job.cubic);
  EXPECT_TRUE(p.options->stats);
}

TEST(CliOptionsTest, DefaultsWithoutFlags) {
  ParsedCli p = Parse({"a.obj", "-o", "a.nrrd", "-r", "8"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_TRUE(p.options->server.empty());
  EXPECT_EQ(p.options->deadline.count(), 0);
  EXPECT_EQ(p.options->retries, 6);
  EXPECT_EQ(p.options->jobs, 1u);
  EXPECT_EQ(p.options->position_bits, 0);
  EXPECT_EQ(p.options->job.padding, 0u);
  EXPECT_FALSE(p.options->job.bounds);
  EXPECT_FALSE(p.options->job.cubic) << "nrrd needs no cube";
  EXPECT_EQ(p.options->job.engine.method, gpu::Method::kGrouped);
  EXPECT_EQ(p.options->job.engine.mode, gpu::Mode::kSolid);
  EXPECT_EQ(p.options->job.engine.vote, gpu::Vote::kLeakAware);
  EXPECT_TRUE(p.options->job.engine.batching);
  EXPECT_EQ(p.options->backend.kind, gpu::BackendKind::kAuto);
  EXPECT_EQ(p.options->backend.egl_device, "auto");
  EXPECT_FALSE(p.options->quiet || p.options->stats || p.options->skip_existing || p.options->help);
  EXPECT_FALSE(p.options->security.tls);
}

TEST(CliOptionsTest, EveryVoteParsesAndGoesOnTheWireAsItsProtoValue) {
  const std::tuple<const char*, gpu::Vote, voxelizer::v1::Vote> votes[] = {
      {"winding", gpu::Vote::kWinding, voxelizer::v1::VOTE_WINDING},
      {"leak-aware", gpu::Vote::kLeakAware, voxelizer::v1::VOTE_LEAK_AWARE},
      {"plain", gpu::Vote::kPlain, voxelizer::v1::VOTE_PLAIN}};
  for (const auto& [name, vote, wire] : votes) {
    ParsedCli p = Parse({"a.obj", "-o", "a.nrrd", "-r", "8", "--vote", name});
    ASSERT_TRUE(p.options) << name << ": " << p.error;
    EXPECT_EQ(p.options->job.engine.vote, vote) << name;
    EXPECT_EQ(ToWireOptions(p.options->job, "a.obj").vote(), wire) << name;
  }
  EXPECT_EQ(ToWireOptions(JobSettings(), "a.obj").vote(), voxelizer::v1::VOTE_LEAK_AWARE)
      << "the default vote is leak-aware, proto value 0";
}

TEST(CliOptionsTest, LocalAndServerActInTheOrderGiven) {
  ParsedCli local_last = Parse({"a.obj", "-o", "a.binvox", "-r", "8", "--server", "h:1", "--local"});
  ASSERT_TRUE(local_last.options) << local_last.error;
  EXPECT_TRUE(local_last.options->server.empty());
  ParsedCli server_last = Parse({"a.obj", "-o", "a.binvox", "-r", "8", "--local", "--server", "h:1"});
  ASSERT_TRUE(server_last.options) << server_last.error;
  EXPECT_EQ(server_last.options->server, "h:1");
}

TEST(CliOptionsTest, BoundsTakeExactlySixNumbersAndTheRestAreInputs) {
  ParsedCli p = Parse({"--out-dir", "o", "-r", "8", "--bounds", "-1.5", "-2", "-3e0", "1", "2", "3",
                       "a.obj", "b.obj"});
  ASSERT_TRUE(p.options) << p.error;
  EXPECT_EQ(p.options->inputs, (std::vector<std::string>{"a.obj", "b.obj"}));
  ASSERT_TRUE(p.options->job.bounds);
  EXPECT_EQ(p.options->job.bounds->min.x, -1.5);
  EXPECT_EQ(p.options->job.bounds->max.y, 2.0);
  for (const std::vector<const char*>& bounds :
       {std::vector<const char*>{"--bounds", "0", "0", "0", "1", "1", "--quiet"},
        std::vector<const char*>{"--bounds", "0", "0", "0", "1", "1", "a.obj"},
        std::vector<const char*>{"--bounds", "0", "0", "0", "1", "1", "inf"}}) {
    std::vector<const char*> argv = {"voxelize", "a.obj", "-o", "a.binvox", "-r", "8"};
    argv.insert(argv.end(), bounds.begin(), bounds.end());
    ParsedCli bad = ParseCli(int(argv.size()), argv.data());
    EXPECT_FALSE(bad.options) << bounds.back();
    EXPECT_NE(bad.error.find("--bounds: needs six numbers"), std::string::npos) << bad.error;
  }
}

TEST(CliOptionsTest, NumbersAndDurationsAreStrict) {
  const std::vector<std::pair<std::vector<const char*>, std::string>> cases = {
      {{"-r", "12x"}, "--resolution: needs a positive integer"},
      {{"-r", "0x10"}, "--resolution: needs a positive integer"},
      {{"-r", "-1"}, "--resolution: needs a positive integer"},
      {{"-r", " 12"}, "--resolution: needs a positive integer"},
      {{"-r", "4294967296"}, "--resolution: needs a positive integer"},
      {{"--voxel-size", "inf"}, "--voxel-size: needs a positive number"},
      {{"--voxel-size", "nan"}, "--voxel-size: needs a positive number"},
      {{"--voxel-size", "1e999"}, "--voxel-size: needs a positive number"},
      {{"--voxel-size", "0"}, "--voxel-size: needs a positive number"},
      {{"-r", "8", "--padding", "4097"}, "--padding: needs an integer in 0..4096"},
      {{"-r", "8", "--retries", "101"}, "--retries: needs an integer in 0..100"},
      {{"-r", "8", "-j", "257"}, "--jobs: needs an integer in 1..256"},
      {{"-r", "8", "--deadline", "0"}, "--deadline: needs a positive duration"},
      {{"-r", "8", "--deadline", "-1s"}, "--deadline: needs a positive duration"},
      {{"-r", "8", "--deadline", "10x"}, "--deadline: needs a positive duration"},
      {{"-r", "8", "--deadline", "1e999s"}, "--deadline: needs a positive duration"},
      {{"-r", "8", "--deadline", "10S"}, "--deadline: needs a positive duration"},
      {{"-r", "8", "--quantization-bits", "automatic"}, "--quantization-bits: must be auto"},
      {{"-r", "8", "--mode", "hollow"}, "--mode: must be solid, surface or solid+surface"},
      {{"-r", "8", "--vote", "x"}, "--vote: must be winding, leak-aware or plain"},
      {{"-r", "8", "--grouping", "x"}, "--grouping: must be adaptive or components"},
      {{"-r", "8", "--backend", "vulkan"}, "--backend: must be auto, gl or cpu"},
      {{"-r", "8", "--egl-device", ""}, "--egl-device: must be auto"},
      {{"-r", "8", "--server", ""}, "--server: needs a gRPC target"},
      {{"-r", "8", "--tls-key"}, "--tls-key: needs a file path"},
      {{"-r", "8", "--tls-server-name="}, "--tls-server-name: needs a host name"},
      {{"-r", "8", "--tls=yes"}, "--tls: takes no value"},
  };
  ExpectRefused({"a.obj", "-o", "x.binvox"}, cases);
  const std::vector<std::pair<const char*, int64_t>> durations = {
      {"2.5", 2500}, {"10s", 10000}, {"250ms", 250}, {"5m", 300000}, {"1h", 3600000}, {"0.0001", 1}};
  for (const auto& [text, ms] : durations) {
    ParsedCli p = Parse({"a.obj", "-o", "x.binvox", "-r", "8", "--deadline", text});
    ASSERT_TRUE(p.options) << text << ": " << p.error;
    EXPECT_EQ(p.options->deadline.count(), ms) << text;
  }
}

TEST(CliOptionsTest, UnknownFlagsAreUsageErrorsEvenAfterInputs) {
  for (const char* flag : {"--frobnicate=1", "-x", "--Quiet"}) {
    ParsedCli p = Parse({"a.obj", "-o", "x.binvox", "-r", "8", flag});
    EXPECT_FALSE(p.options) << flag;
    EXPECT_EQ(p.error, "unknown argument '" + std::string(flag) + "'");
  }
}

TEST(CliOptionsTest, HelpStopsTheParseWhereItIsRead) {
  ParsedCli after = Parse({"-h", "--jobs", "0", "--frobnicate"});
  ASSERT_TRUE(after.options) << after.error;
  EXPECT_TRUE(after.options->help);
  ParsedCli before = Parse({"--jobs", "0", "--help"});
  EXPECT_FALSE(before.options) << "a bad value before --help is reported";
  ParsedCli unknown = Parse({"--frobnicate", "--help"});
  EXPECT_FALSE(unknown.options);
  EXPECT_EQ(unknown.error, "unknown argument '--frobnicate'");
}

TEST(CliOptionsTest, ATextFlagWithoutItsValueNeverTakesTheNextFlag) {
  const std::vector<std::pair<std::vector<const char*>, std::string>> cases = {
      {{"a.obj", "-r", "8", "--out-dir=", "-j", "2"}, "--out-dir: needs a folder"},
      {{"a.obj", "-r", "8", "--out-dir", "--quiet"}, "--out-dir: needs a folder"},
      {{"a.obj", "-r", "8", "-o", "--quiet"}, "--output: needs an output file"},
      {{"a.obj", "-o", "a.binvox", "-r", "8", "--server=", "--quiet"}, "--server: needs a gRPC target"},
      {{"--health", "--tls"}, "--health: needs a gRPC target"},
      {{"a.obj", "-o", "a.binvox", "-r", "8", "--tls-ca", "--tls-cert", "c.pem"}, "--tls-ca: needs a file path"},
  };
  ExpectRefused({}, cases);
}

TEST(CliOptionsTest, HelpListsEveryFlagGroupedWithItsShortName) {
  const std::string usage = kCliUsage;
  for (const char* line : {"\n  -o, --output OUT    ", "\n  -r, --resolution N  ", "\n  -j, --jobs N        ",
                           "\n  -h, --help          ", "\n  --bounds X0 Y0 Z0 X1 Y1 Z1\n", "\n  --tls-ca FILE       ",
                           "\n  --auth-token-file F ", "\nGrid:\n", "\nSecurity (for --server and --health"})
    EXPECT_NE(usage.find(line), std::string::npos) << line;
  for (const char* flag : {"--server", "--local", "--out-dir", "--format", "--skip-existing", "--voxel-size",
                           "--padding", "--cubic", "--method", "--mode", "--vote", "--grouping", "--no-batching",
                           "--deadline", "--retries", "--quantization-bits", "--backend", "--egl-device", "--tls",
                           "--tls-cert", "--tls-key", "--tls-server-name", "--health", "--quiet", "--stats"})
    EXPECT_NE(usage.find("\n  " + std::string(flag) + " "), std::string::npos) << flag;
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
