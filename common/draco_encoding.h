// Draco encoding of a mesh for upload. Positions are stored unquantized by default: Draco's
// usual 11-bit quantization merges nearby vertices and drops faces, which changes the parts the
// voxelizer groups (the client issue measured 85 engine parts fused into 38).
#pragma once

#include <string>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel {

// quantization_bits 0: float positions, exact. INVALID_ARGUMENT for a mesh with no triangle
// or an index out of range; INTERNAL if Draco refuses.
StatusOr<std::string> EncodeDracoMesh(const Mesh& mesh, int quantization_bits = 0);

}  // namespace voxel
