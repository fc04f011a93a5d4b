// Test helper: Draco bytes that are not a mesh (for the decoders' rejection tests).
#pragma once

#include <memory>
#include <string>

#include "draco/compression/encode.h"
#include "draco/core/encoder_buffer.h"
#include "draco/mesh/triangle_soup_mesh_builder.h"
#include "draco/point_cloud/point_cloud_builder.h"

namespace voxel::testing {

// A valid Draco point cloud of three points.
inline std::string EncodePointCloud() {
  draco::PointCloudBuilder builder;
  builder.Start(3);
  const int att = builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  const float xyz[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  for (uint32_t i = 0; i < 3; ++i)
    builder.SetAttributeValueForPoint(att, draco::PointIndex(i), xyz[i]);
  std::unique_ptr<draco::PointCloud> cloud = builder.Finalize(false);
  draco::Encoder encoder;
  draco::EncoderBuffer buffer;
  if (!encoder.EncodePointCloudToBuffer(*cloud, &buffer).ok()) return {};
  return std::string(buffer.data(), buffer.size());
}

// One triangle whose POSITION attribute has three components of `type`, each vertex's bytes
// `vertex_bytes` (3 * the type's size each), encoded sequentially and unquantized so that the
// bytes arrive as they are; "" if Draco refuses to encode it.
inline std::string EncodeTriangleWithPositionType(draco::DataType type,
                                                  const std::string (&vertex_bytes)[3]) {
  draco::TriangleSoupMeshBuilder builder;
  builder.Start(1);
  const int att = builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, type);
  builder.SetAttributeValuesForFace(att, draco::FaceIndex(0), vertex_bytes[0].data(),
                                    vertex_bytes[1].data(), vertex_bytes[2].data());
  std::unique_ptr<draco::Mesh> mesh = builder.Finalize();
  if (!mesh) return {};
  draco::Encoder encoder;
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer buffer;
  if (!encoder.EncodeMeshToBuffer(*mesh, &buffer).ok()) return {};
  return std::string(buffer.data(), buffer.size());
}

}  // namespace voxel::testing
