// Choosing how a mesh is Draco-encoded for upload. Quantization must not change what the server
// voxelizes: Draco's default 11 position bits merges nearby vertices and drops faces, and on
// real models it fuses separate parts (an engine's 85 parts into 38), which changes the engine's
// grouping. So every quantized encoding is decoded and checked against the input before it is
// used.
#pragma once

#include <cstddef>
#include <string>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel::client {

struct UploadEncodingOptions {
  // -1: automatic (default): the fewest bits in [11, 30] whose decoded mesh keeps every face and
  //     the same connected components and whose largest position error is under max_error, when
  //     that is smaller than the exact encoding; otherwise exact floats. Never fails on geometry.
  //  0: exact float positions (no quantization), Edgebreaker when it keeps every face.
  //  N in [1, 30]: exactly N bits, still checked: FAILED_PRECONDITION names what changed (faces
  //     or components) and suggests more bits or 0. max_error is then only measured, not enforced:
  //     the user asked for N.
  int position_bits = -1;
  // World units; the caller passes a tenth of the voxel size. <= 0: no bound.
  double max_error = 0.0;
};

struct UploadEncoding {
  std::string draco;       // the bytes to upload
  int position_bits = 0;   // what was used (0 = exact)
  double max_error = 0.0;  // largest |decoded - original| coordinate error measured
  size_t exact_bytes = 0;  // size of the exact encoding (always computed: it is the fallback)
};

// "Keeps every face": the decoded triangle count equals the input's, and so does the number of
// triangles gpu::PrepareMesh keeps (non-degenerate after welding). "Same components": the same
// number of gpu::Grouping::kComponents groups. The error is measured on a sequential encoding
// (which keeps faces and corners in order, so it compares corner by corner); the bytes are the
// Edgebreaker encoding with the same bits when that is smaller, keeps the shape and decodes to
// the same position values, else the sequential one (Edgebreaker drops degenerate faces). Cost:
// each try is two encodes, two decodes and two PrepareMesh runs; usually one try suffices.
// A mesh without triangles is encoded exact in every mode; one with a non-finite position in
// automatic mode (an explicit N gives FAILED_PRECONDITION: quantization cannot keep it).
// Errors: INVALID_ARGUMENT for position_bits outside [-1, 30] or an index out of range;
// FAILED_PRECONDITION as above; INTERNAL if Draco fails.
StatusOr<UploadEncoding> EncodeForUpload(const Mesh& mesh, const UploadEncodingOptions& options);

}  // namespace voxel::client
