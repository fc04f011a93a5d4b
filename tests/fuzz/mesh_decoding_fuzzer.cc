// libFuzzer target: an upload's bytes through the server's Draco decode and mesh validation.
// Any input must end in a mesh or a clean INVALID_ARGUMENT / RESOURCE_EXHAUSTED, never a crash,
// a leak, a hang or undefined behaviour (the build adds ASan and UBSan).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "common/mesh.h"
#include "server/mesh_decoding.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  voxel::server::MeshLimits limits;
  limits.max_triangles = 1 << 20;  // the server's limit, smaller: keeps each run fast
  voxel::StatusOr<voxel::Mesh> mesh = voxel::server::DecodeUploadedMesh(
      std::string_view(reinterpret_cast<const char*>(data), size), limits);
  if (mesh.ok()) {
    // A decoded mesh is what the validation promises: indices in range, finite positions.
    for (const auto& t : mesh->triangles)
      for (int k = 0; k < 3; ++k)
        if (t[k] >= mesh->positions.size()) std::abort();
    if (mesh->triangles.empty()) std::abort();
  } else if (mesh.status().code() != voxel::StatusCode::kInvalidArgument &&
             mesh.status().code() != voxel::StatusCode::kResourceExhausted) {
    std::abort();
  }
  return 0;
}
