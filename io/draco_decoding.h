// Decoding of Draco-compressed triangle meshes (a .drc file, or bytes from the wire).
// Draco headers stay inside the .cc so that callers do not inherit them.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel::io {

// Positions come out as one entry per distinct POSITION value of the file (Draco may map
// several points to one value), so welded topology survives decoding.
// Errors: INVALID_ARGUMENT for undecodable or truncated bytes (with Draco's message), a point
// cloud (not a mesh), or a mesh without a POSITION attribute.
StatusOr<Mesh> DecodeDracoMesh(const uint8_t* data, size_t size);

}  // namespace voxel::io
