#include "client/cli/flag_values.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace voxel::client {

std::optional<uint64_t> ParseUnsigned(const std::string& text, uint64_t max) {
  if (text.empty() || text[0] < '0' || text[0] > '9') return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
  if (errno != 0 || *end != '\0' || v > max) return std::nullopt;
  return uint64_t(v);
}

std::optional<double> ParseFinite(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || *end != '\0' || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<std::chrono::milliseconds> ParseDuration(const std::string& text) {
  struct Unit {
    const char* suffix;
    double ms;
  };
  static constexpr Unit kUnits[] = {{"ms", 1.0}, {"s", 1e3}, {"m", 60e3}, {"h", 3600e3}};
  for (const Unit& unit : kUnits) {
    const std::string suffix = unit.suffix;
    if (text.size() > suffix.size() && text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0) {
      std::optional<double> v = ParseFinite(text.substr(0, text.size() - suffix.size()));
      if (!v || !(*v > 0) || *v * unit.ms > 1e12) return std::nullopt;
      return std::chrono::milliseconds(int64_t(std::ceil(*v * unit.ms)));
    }
  }
  std::optional<double> seconds = ParseFinite(text);
  if (!seconds || !(*seconds > 0) || *seconds > 1e9) return std::nullopt;
  return std::chrono::milliseconds(int64_t(std::ceil(*seconds * 1e3)));
}

std::vector<std::string> SplitCommas(const std::string& text) {
  std::vector<std::string> items;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    items.push_back(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) return items;
    start = comma + 1;
  }
}

}  // namespace voxel::client
