#include "server/bearer_tokens.h"

#include <sys/stat.h>

#include <spdlog/spdlog.h>

#include "common/flag_files.h"

namespace voxel::server {
namespace {

constexpr std::chrono::seconds kLookInterval{1};
constexpr std::string_view kBearer = "Bearer ";

// Time independent of where the first difference is, so that response times do not reveal how
// much of a guess was right. The length is not secret.
bool SameBytes(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

}  // namespace

std::optional<BearerTokens::FileStamp> BearerTokens::StampOf(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return std::nullopt;
  return FileStamp{int64_t(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec,
                   int64_t(st.st_size)};
}

StatusOr<std::unique_ptr<BearerTokens>> BearerTokens::Load(const std::string& path) {
  std::unique_ptr<BearerTokens> tokens(new BearerTokens(path));
  const std::optional<FileStamp> stamp = StampOf(path);
  ASSIGN_OR_RETURN(const std::string text, ReadFlagFile("--auth-token-file", path));
  StatusOr<std::vector<std::string>> parsed = ParseTokenFile(text);
  if (!parsed.ok()) return InvalidArgument("--auth-token-file " + path + ": " + parsed.status().message());
  tokens->tokens_ = std::move(parsed).value();
  tokens->stamp_ = stamp.value_or(FileStamp{});
  tokens->next_look_ = std::chrono::steady_clock::now() + kLookInterval;
  return tokens;
}

std::vector<std::string> BearerTokens::Current() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (now < next_look_) return tokens_;
  next_look_ = now + kLookInterval;
  const std::optional<FileStamp> stamp = StampOf(path_);
  if (!stamp || *stamp == stamp_) return tokens_;
  StatusOr<std::string> text = ReadFlagFile("--auth-token-file", path_);
  StatusOr<std::vector<std::string>> parsed =
      text.ok() ? ParseTokenFile(text.value()) : StatusOr<std::vector<std::string>>(text.status());
  if (!parsed.ok()) {
    spdlog::warn("--auth-token-file {} changed but is not usable ({}); keeping the {} tokens loaded",
                 path_, parsed.status().message(), tokens_.size());
    stamp_ = *stamp;  // warn once per change, not once a second
    return tokens_;
  }
  tokens_ = std::move(parsed).value();
  stamp_ = *stamp;
  spdlog::info("--auth-token-file {} reloaded: {} tokens", path_, tokens_.size());
  return tokens_;
}

Status BearerTokens::Check(std::optional<std::string_view> authorization) const {
  if (!authorization)
    return Unauthenticated("this server requires a bearer token (metadata \"authorization: Bearer <token>\")");
  if (authorization->substr(0, kBearer.size()) != kBearer)
    return Unauthenticated("the authorization metadata must be \"Bearer <token>\"");
  const std::string_view presented = TrimWhitespace(authorization->substr(kBearer.size()));
  bool known = false;
  for (const std::string& token : Current()) known |= SameBytes(presented, token);
  if (!known) return Unauthenticated("the bearer token is not accepted");
  return Status::Ok();
}

}  // namespace voxel::server
