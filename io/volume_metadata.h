// What a volume file may say about how it was made, for the formats that carry metadata.
#pragma once

#include <cstdint>
#include <string>

namespace voxel::io {

struct VolumeMetadata {
  std::string source;  // the input mesh's path, as given
  std::string mode;    // "solid", "surface" or "solid+surface"
  std::string method;  // e.g. "grouped", "traditional"
  std::string vote;    // "winding", "leak-aware" or "plain"
  uint32_t groups = 0;  // parts after grouping
};

}  // namespace voxel::io
