// Draco encoding of a mesh for upload. Positions are stored unquantized by default: Draco's
// usual 11-bit quantization merges nearby vertices and drops faces, which changes the parts the
// voxelizer groups (the client issue measured 85 engine parts fused into 38).
#pragma once

#include <string>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel::io {

struct DracoEncodeOptions {
  bool sequential = false;    // MESH_SEQUENTIAL_ENCODING instead of Edgebreaker
  int quantization_bits = 0;  // 0: float positions, exact
  int speed = 5;              // Draco's encode/decode speed option, 0 (smallest) .. 10 (fastest)
};

// INVALID_ARGUMENT for an index out of range; INTERNAL if Draco refuses. A mesh without
// triangles encodes (its receiver decides whether that is an error).
StatusOr<std::string> EncodeDracoMesh(const Mesh& mesh, const DracoEncodeOptions& options = {});

}  // namespace voxel::io
