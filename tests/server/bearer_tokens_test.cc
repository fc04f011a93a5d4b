// --auth-token-file: the token file's format, the check of a call's authorization metadata,
// reloading on change, and the service refusing calls without a listed token (health open).
#include "server/bearer_tokens.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "common/flag_files.h"
#include "tests/server/grpc_probes.h"
#include "tests/server/server_test_util.h"

namespace voxel::server::testing {
namespace {

std::string TempFile(const std::string& text) {
  char path[] = "/tmp/voxel_tokens_XXXXXX";
  const int fd = mkstemp(path);
  EXPECT_GE(fd, 0);
  close(fd);
  std::ofstream(path, std::ios::trunc) << text;
  return path;
}

// Replaces the file the way a rotation does (a new file renamed over it).
void Replace(const std::string& path, const std::string& text) {
  std::ofstream(path + ".new", std::ios::trunc) << text;
  ASSERT_EQ(std::rename((path + ".new").c_str(), path.c_str()), 0);
}

TEST(BearerTokensTest, OneTokenPerLineCommentsAndBlankLinesIgnored) {
  StatusOr<std::vector<std::string>> tokens =
      ParseTokenFile("# pipeline A\n  alpha-1 \n\n\tbeta.2\r\n# old: gamma\n");
  ASSERT_TRUE(tokens.ok()) << tokens.status().ToString();
  EXPECT_EQ(tokens.value(), (std::vector<std::string>{"alpha-1", "beta.2"}));

  for (const char* text : {"", "\n\n", "# only a comment\n"}) {
    StatusOr<std::vector<std::string>> none = ParseTokenFile(text);
    EXPECT_EQ(none.status().code(), StatusCode::kInvalidArgument) << text;
    EXPECT_NE(none.status().message().find("no token"), std::string::npos);
  }
  StatusOr<std::vector<std::string>> pasted = ParseTokenFile("ok\nBearer abc\n");
  EXPECT_EQ(pasted.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(pasted.status().message().find("line 2"), std::string::npos) << pasted.status().message();
}

TEST(BearerTokensTest, CheckAcceptsOnlyBearerWithAListedToken) {
  const std::string path = TempFile("alpha\nbeta\n");
  StatusOr<std::unique_ptr<BearerTokens>> tokens = BearerTokens::Load(path);
  ASSERT_TRUE(tokens.ok()) << tokens.status().ToString();
  const BearerTokens& t = *tokens.value();
  EXPECT_TRUE(t.Check("Bearer alpha").ok());
  EXPECT_TRUE(t.Check("Bearer beta").ok());
  struct Case {
    std::optional<std::string_view> header;
    const char* says;
  };
  for (const Case& c : {Case{std::nullopt, "requires a bearer token"}, Case{"alpha", "Bearer <token>"},
                        Case{"Basic YWxwaGE=", "Bearer <token>"}, Case{"Bearer alph", "not accepted"},
                        Case{"Bearer alphaa", "not accepted"}, Case{"Bearer ", "not accepted"},
                        Case{"Bearer Alpha", "not accepted"}}) {
    const Status s = t.Check(c.header);
    EXPECT_EQ(s.code(), StatusCode::kUnauthenticated) << (c.header ? *c.header : "(none)");
    EXPECT_NE(s.message().find(c.says), std::string::npos) << s.message();
  }
  std::remove(path.c_str());
}

TEST(BearerTokensTest, AChangedFileIsReloadedAndABrokenOneKeepsTheOldTokens) {
  const std::string path = TempFile("first\n");
  StatusOr<std::unique_ptr<BearerTokens>> loaded = BearerTokens::Load(path);
  ASSERT_TRUE(loaded.ok());
  const BearerTokens& t = *loaded.value();
  Replace(path, "second\nthird-token\n");
  // Looked at most once a second.
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EXPECT_TRUE(t.Check("Bearer second").ok());
  EXPECT_EQ(t.Check("Bearer first").code(), StatusCode::kUnauthenticated);

  Replace(path, "# emptied by mistake\n");
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EXPECT_TRUE(t.Check("Bearer second").ok()) << "an unusable file must not lock everyone out";
  std::remove(path.c_str());
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EXPECT_TRUE(t.Check("Bearer third-token").ok()) << "a deleted file keeps the tokens too";
}

TEST(BearerTokensTest, LoadNamesTheFlagAndFile) {
  StatusOr<std::unique_ptr<BearerTokens>> missing = BearerTokens::Load("/nonexistent/tokens");
  EXPECT_EQ(missing.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.status().message().find("--auth-token-file /nonexistent/tokens"), std::string::npos)
      << missing.status().message();
}

TEST(AuthTest, EveryVoxelizerCallNeedsAListedTokenAndHealthAndReflectionStayOpen) {
  const std::string path = TempFile("s3cret-token\n");
  ServerConfig config = TestConfig(1);
  config.auth_token_file = path;
  TestServer t = StartServer(config);
  ASSERT_TRUE(t.server);
  const std::string sphere = EncodeDraco(TestSphere());

  StatusOr<client::RemoteResult> anonymous = t.client->Voxelize(sphere, Resolution(16), 30s);
  EXPECT_EQ(anonymous.status().code(), StatusCode::kUnauthenticated) << anonymous.status().ToString();
  EXPECT_EQ(t.client->GetServerInfo(10s).status().code(), StatusCode::kUnauthenticated);
  client::VoxelizerClient wrong(t.channel, {}, "s3cret-tokem");
  EXPECT_EQ(wrong.Voxelize(sphere, Resolution(16), 30s).status().code(), StatusCode::kUnauthenticated);
  EXPECT_EQ(CheckHealth(t.channel), Health::kServing) << "health is for probes, which carry no token";
  EXPECT_NE(ListServicesReply(t.channel).find("voxelizer.v1.Voxelizer"), std::string::npos)
      << "reflection is for tooling and stays open too";

  client::VoxelizerClient known(t.channel, {}, "s3cret-token");
  StatusOr<client::RemoteResult> ok = known.Voxelize(sphere, Resolution(16), 30s);
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_TRUE(ok->volume == EngineVolume(sphere, Resolution(16)));
  StatusOr<v1::ServerInfo> info = known.GetServerInfo(10s);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_EQ(info->outcomes().at("UNAUTHENTICATED"), 2u);  // Voxelize calls only
  EXPECT_EQ(info->outcomes().at("OK"), 1u);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace voxel::server::testing
