// What a Draco mesh declares about its size before its connectivity, read without decoding it.
// A server can refuse an oversized mesh from these counts before spending seconds and
// gigabytes on the decode (a 156 KB file can decode to 4.5 million triangles).
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace voxel::io {

struct DracoMeshCounts {
  uint64_t faces = 0;
  // Sequential encoding: the points; edgebreaker: the encoded vertices (before attribute seams
  // split them into points).
  uint64_t vertices = 0;
};

// The counts from the header, metadata and connectivity header of a Draco triangle mesh
// (bitstream 2.x, sequential or edgebreaker encoding; layout from Draco's decoders and the
// KHR_draco_mesh_compression specification). nullopt for anything else (a point cloud, an older
// or newer bitstream, truncated or malformed bytes): the full decoder then decides. Reads at
// most the first few hundred bytes plus the metadata, whatever the file size.
std::optional<DracoMeshCounts> PeekDracoMeshCounts(std::string_view bytes);

struct DracoVersion {
  int major = 0, minor = 0;
};
// The bitstream version of bytes that start as a Draco file; nullopt for anything else.
std::optional<DracoVersion> PeekDracoVersion(std::string_view bytes);

}  // namespace voxel::io
