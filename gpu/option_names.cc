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

template <typename T, size_t N>
const char* NameOf(T value, const std::pair<std::string_view, T> (&table)[N]) {
  for (const auto& [key, entry] : table)
    if (entry == value) return key.data();
  return "?";
}

constexpr std::pair<std::string_view, Method> kMethods[] = {
    {"grouped", Method::kGrouped}, {"traditional", Method::kTraditional},
    {"x", Method::kAxisX}, {"y", Method::kAxisY}, {"z", Method::kAxisZ}};
constexpr std::pair<std::string_view, Mode> kModes[] = {
    {"solid", Mode::kSolid}, {"surface", Mode::kSurface}, {"solid+surface", Mode::kSolidAndSurface}};
constexpr std::pair<std::string_view, Vote> kVotes[] = {
    {"winding", Vote::kWinding}, {"leak-aware", Vote::kLeakAware}, {"plain", Vote::kPlain}};
constexpr std::pair<std::string_view, Grouping> kGroupings[] = {
    {"adaptive", Grouping::kAdaptive}, {"components", Grouping::kComponents}};

}  // namespace

std::optional<Method> ParseMethod(std::string_view name) { return Find(name, kMethods); }
std::optional<Mode> ParseMode(std::string_view name) { return Find(name, kModes); }
std::optional<Vote> ParseVote(std::string_view name) { return Find(name, kVotes); }
std::optional<Grouping> ParseGrouping(std::string_view name) { return Find(name, kGroupings); }

const char* MethodName(Method method) { return NameOf(method, kMethods); }
const char* ModeName(Mode mode) { return NameOf(mode, kModes); }
const char* VoteName(Vote vote) { return NameOf(vote, kVotes); }

}  // namespace voxel::gpu
