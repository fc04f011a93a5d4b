// The user-facing names of the engine's options, shared by every command-line tool.
#pragma once

#include <optional>
#include <string_view>

#include "gpu/voxelizer.h"

namespace voxel::gpu {

std::optional<Method> ParseMethod(std::string_view name);      // grouped traditional x y z
std::optional<Mode> ParseMode(std::string_view name);          // solid surface solid+surface
std::optional<Vote> ParseVote(std::string_view name);          // leak-aware plain
std::optional<Grouping> ParseGrouping(std::string_view name);  // adaptive components
// The names the Parse functions accept, "?" for a value outside the enum.
const char* MethodName(Method method);
const char* ModeName(Mode mode);
const char* VoteName(Vote vote);

}  // namespace voxel::gpu
