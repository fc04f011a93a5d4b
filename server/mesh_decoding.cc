#include "server/mesh_decoding.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "io/draco_decoding.h"
#include "io/draco_header.h"

namespace voxel::server {
namespace {

std::string Describe(const glm::vec3& p) {
  char text[96];
  std::snprintf(text, sizeof(text), "(%g, %g, %g)", double(p.x), double(p.y), double(p.z));
  return text;
}

Status TooManyTriangles(uint64_t triangles, const MeshLimits& limits) {
  return ResourceExhausted("mesh: " + std::to_string(triangles) +
                           " triangles exceed the server's max_triangles of " +
                           std::to_string(limits.max_triangles));
}

}  // namespace

StatusOr<Mesh> DecodeUploadedMesh(std::string_view bytes, const MeshLimits& limits) {
  if (bytes.empty()) return InvalidArgument("mesh_chunk: no mesh bytes were sent");
  // Bitstreams before 2.0 (Draco's encoders before 1.0, 2017) declare their counts in a layout
  // the peek below does not read, and Draco's decoder reserves whatever they declare (a 53-byte
  // file asked for 5.5 GB; found by the fuzzer): uploads take 2.x only. Local files of any
  // version still load (the CLI re-encodes what it sends).
  if (const std::optional<io::DracoVersion> version = io::PeekDracoVersion(bytes);
      version && version->major < 2)
    return InvalidArgument("mesh: Draco bitstream " + std::to_string(version->major) + "." +
                           std::to_string(version->minor) +
                           " is older than 2.0, which the server does not decode; re-encode it "
                           "with draco_encoder 1.0 or later");
  // From the counts the file declares, before the decode: a decompression bomb is refused in
  // microseconds instead of after seconds of decoding. The check after the decode stays (the
  // peek reads only the bitstreams it knows).
  if (const std::optional<io::DracoMeshCounts> declared = io::PeekDracoMeshCounts(bytes);
      declared && declared->faces > limits.max_triangles)
    return TooManyTriangles(declared->faces, limits);
  StatusOr<Mesh> decoded =
      io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  if (!decoded.ok())
    return Status(decoded.status().code(), "mesh: " + decoded.status().message());
  Mesh mesh = std::move(decoded).value();

  if (mesh.triangles.empty()) return InvalidArgument("mesh: has no triangles");
  if (mesh.triangles.size() > limits.max_triangles)
    return TooManyTriangles(mesh.triangles.size(), limits);
  // The decoder checks indices too; checking again costs little and keeps the engine's
  // precondition local to where it is promised.
  const size_t vertices = mesh.positions.size();
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const glm::uvec3& tri = mesh.triangles[t];
    for (int c = 0; c < 3; ++c)
      if (tri[c] >= vertices)
        return InvalidArgument("mesh: triangle " + std::to_string(t) + " uses vertex " +
                               std::to_string(tri[c]) + " of " + std::to_string(vertices));
  }
  for (size_t v = 0; v < vertices; ++v) {
    const glm::vec3& p = mesh.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      return InvalidArgument("mesh: position " + std::to_string(v) + " is not finite " +
                             Describe(p));
  }
  return mesh;
}

uint64_t MeshBytes(const Mesh& mesh) {
  return uint64_t(mesh.positions.size()) * sizeof(glm::vec3) +
         uint64_t(mesh.triangles.size()) * sizeof(glm::uvec3);
}

}  // namespace voxel::server
