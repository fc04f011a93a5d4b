// The uploaded Draco bytes -> a Mesh the engine may be given, or why not.
//
// io::DecodeDracoMesh (common/) already rejects undecodable bytes, point clouds and meshes without
// positions; here the server adds what it needs before spending a worker on the mesh: at least
// one triangle, no more than its limit, every index in range and every position finite (a NaN
// would otherwise poison the grid fit and every pass).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel::server {

struct MeshLimits {
  uint64_t max_triangles = 50'000'000;
};

// INVALID_ARGUMENT with a message starting "mesh_chunk:" (no bytes) or "mesh:" (undecodable,
// truncated, point cloud, no positions, no triangles, out-of-range index, non-finite position);
// RESOURCE_EXHAUSTED when the mesh has more than max_triangles triangles.
StatusOr<Mesh> DecodeUploadedMesh(std::string_view draco_bytes, const MeshLimits& limits);

// Bytes a decoded mesh occupies (for the admission estimate).
uint64_t MeshBytes(const Mesh& mesh);

}  // namespace voxel::server
