#include "io/draco_encoding.h"

#include <memory>

#include "draco/compression/encode.h"
#include "draco/core/encoder_buffer.h"
#include "draco/mesh/triangle_soup_mesh_builder.h"

namespace voxel::io {

StatusOr<std::string> EncodeDracoMesh(const Mesh& mesh, const DracoEncodeOptions& options) {
  draco::TriangleSoupMeshBuilder builder;
  builder.Start(int(mesh.triangles.size()));
  const int position = builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    const glm::uvec3& t = mesh.triangles[f];
    if (t.x >= mesh.positions.size() || t.y >= mesh.positions.size() || t.z >= mesh.positions.size())
      return InvalidArgument("mesh: triangle " + std::to_string(f) + " has an index out of range");
    builder.SetAttributeValuesForFace(position, draco::FaceIndex(uint32_t(f)), &mesh.positions[t.x].x,
                                      &mesh.positions[t.y].x, &mesh.positions[t.z].x);
  }
  std::unique_ptr<draco::Mesh> soup = builder.Finalize();
  if (!soup) return Internal("draco: could not build the mesh");
  draco::Encoder encoder;
  encoder.SetSpeedOptions(options.speed, options.speed);
  if (options.sequential) encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  if (options.quantization_bits > 0)
    encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, options.quantization_bits);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeMeshToBuffer(*soup, &buffer);
  if (!status.ok()) return Internal(std::string("draco: encoding failed: ") + status.error_msg());
  return std::string(buffer.data(), buffer.size());
}

}  // namespace voxel::io
