#include "gpu/option_names.h"

#include <utility>

namespace voxel::gpu {
namespace {

template <typename T, size_t N>
std::optional<T> Find(std::string_view name, const std::pair<std::string_view, T> (&table)[N]) {
  for (const auto& [key, value] : table)
    if (key == name) return value;
  return std::nullopt;
}

constexpr std::pair<std::string_view, Method> kMethods[] = {
    {"grouped", Method::kGrouped}, {"traditional", Method::kTraditional},
    {"x", Method::kAxisX}, {"y", Method::kAxisY}, {"z", Method::kAxisZ}};

}  // namespace

std::optional<Method> ParseMethod(std::string_view name) { return Find(name, kMethods); }

std::optional<Mode> ParseMode(std::string_view name) {
  constexpr std::pair<std::string_view, Mode> table[] = {
      {"solid", Mode::kSolid}, {"surface", Mode::kSurface}, {"solid+surface", Mode::kSolidAndSurface}};
  return Find(name, table);
}

std::optional<Vote> ParseVote(std::string_view name) {
  constexpr std::pair<std::string_view, Vote> table[] = {{"leak-aware", Vote::kLeakAware},
                                                         {"plain", Vote::kPlain}};
  return Find(name, table);
}

std::optional<Grouping> ParseGrouping(std::string_view name) {
  constexpr std::pair<std::string_view, Grouping> table[] = {
      {"adaptive", Grouping::kAdaptive}, {"components", Grouping::kComponents}};
  return Find(name, table);
}

const char* MethodName(Method method) {
  for (const auto& [key, value] : kMethods)
    if (value == method) return key.data();
  return "?";
}

}  // namespace voxel::gpu
