#include "common/flag_files.h"

#include <fstream>
#include <sstream>

namespace voxel {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

}  // namespace

std::string_view TrimWhitespace(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

StatusOr<std::string> ReadFlagFile(const std::string& flag, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return InvalidArgument(flag + " " + path + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return InvalidArgument(flag + " " + path + ": cannot be read");
  return text.str();
}

StatusOr<std::string> ReadFlagPem(const std::string& flag, const std::string& path,
                                  const std::string& block) {
  ASSIGN_OR_RETURN(std::string pem, ReadFlagFile(flag, path));
  if (pem.find("-----BEGIN ") == std::string::npos || pem.find(block) == std::string::npos)
    return InvalidArgument(flag + " " + path + ": no PEM " + block + " in the file");
  return pem;
}

StatusOr<std::vector<std::string>> ParseTokenFile(std::string_view text) {
  std::vector<std::string> tokens;
  size_t line_number = 0;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    std::string_view line = TrimWhitespace(text.substr(0, end));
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

}  // namespace voxel
