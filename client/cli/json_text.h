// The little JSON the command-line tools print (stats lines, load reports): a string literal.
#pragma once

#include <string>

namespace voxel::client {

// `s` as a JSON string literal, quotes included; control characters as \u00XX.
std::string JsonString(const std::string& s);

}  // namespace voxel::client
