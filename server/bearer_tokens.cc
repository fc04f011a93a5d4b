#include "server/bearer_tokens.h"

#include <sys/stat.h>

#include <spdlog/spdlog.h>

#include "common/flag_files.h"

namespace voxel::server {
namespace {

constexpr std::chrono::seconds kLookInterval{1};
constexpr std::string_view kBearer = "Bearer ";

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

// Time independent of where the first difference is, so that response times do not reveal how
// much of a guess was right. The length is not secret.
bool SameBytes(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

}  // namespace

StatusOr<std::vector<std::string>> BearerTokens::Parse(std::string_view text) {
  std::vector<std::string> tokens;
  size_t line_number = 0;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    std::string_view line = Trim(text.substr(0, end));
    text.remove_prefix(end == std::string_view::npos ? text.size() : end + 1);
    ++line_number;
    if (line.empty() || line.front() == '#') continue;
    for (char c : line)
      if (IsSpace(c))
        return InvalidArgument("line " + std::to_string(line_number) +
                               ": a token cannot hold whitespace (one token per line, without "
                               "\"Bearer \")");
    tokens.emplace_back(line);
  }
  if (tokens.empty()) return InvalidArgument("no token in the file");
  return tokens;
}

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
  StatusOr<std::vector<std::string>> parsed = Parse(text);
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
      text.ok() ? Parse(text.value()) : StatusOr<std::vector<std::string>>(text.status());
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
  const std::string_view presented = Trim(authorization->substr(kBearer.size()));
  bool known = false;
  for (const std::string& token : Current()) known |= SameBytes(presented, token);
  if (!known) return Unauthenticated("the bearer token is not accepted");
  return Status::Ok();
}

}  // namespace voxel::server
