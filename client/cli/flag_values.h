// Parsing of flag values shared by the command-line tools: strict (the whole text must be the
// value), so "12x" or "1e999" are usage errors rather than silently 12 or infinity.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace voxel::client {

std::optional<uint64_t> ParseUnsigned(const std::string& text, uint64_t max);
std::optional<double> ParseFinite(const std::string& text);
// "10s", "250ms", "5m", "1h", or plain seconds ("2.5"); > 0.
std::optional<std::chrono::milliseconds> ParseDuration(const std::string& text);
// "a,b,c" -> {"a", "b", "c"}; empty items kept (callers reject them).
std::vector<std::string> SplitCommas(const std::string& text);

}  // namespace voxel::client
