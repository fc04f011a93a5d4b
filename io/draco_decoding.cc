#include "io/draco_decoding.h"

#include <limits>
#include <memory>
#include <string>

#include "draco/compression/decode.h"
#include "draco/core/decoder_buffer.h"
#include "draco/mesh/mesh.h"

namespace voxel::io {
namespace {

// Debian's libdraco does not export Status::code_string(), so the names are spelled here.
const char* DracoCodeName(draco::Status::Code code) {
  switch (code) {
    case draco::Status::OK: return "OK";
    case draco::Status::DRACO_ERROR: return "DRACO_ERROR";
    case draco::Status::IO_ERROR: return "IO_ERROR";
    case draco::Status::INVALID_PARAMETER: return "INVALID_PARAMETER";
    case draco::Status::UNSUPPORTED_VERSION: return "UNSUPPORTED_VERSION";
    case draco::Status::UNKNOWN_VERSION: return "UNKNOWN_VERSION";
    case draco::Status::UNSUPPORTED_FEATURE: return "UNSUPPORTED_FEATURE";
  }
  return "UNKNOWN";
}

bool IsNumeric(draco::DataType type) {
  switch (type) {
    case draco::DT_INT8: case draco::DT_UINT8: case draco::DT_INT16: case draco::DT_UINT16:
    case draco::DT_INT32: case draco::DT_UINT32: case draco::DT_INT64: case draco::DT_UINT64:
    case draco::DT_FLOAT32: case draco::DT_FLOAT64:
      return true;
    default:
      return false;
  }
}

const char* DracoTypeName(draco::DataType type) {
  switch (type) {
    case draco::DT_BOOL: return "bool";
    case draco::DT_INVALID: return "an invalid type";
    default: return "an unknown type";
  }
}

// Every Draco failure here stems from the bytes we were given, never from our own state.
Status FromDraco(const draco::Status& status) {
  return InvalidArgument(std::string("draco: ") + DracoCodeName(status.code()) + ": " +
                         status.error_msg_string());
}

}  // namespace

StatusOr<Mesh> DecodeDracoMesh(const uint8_t* data, size_t size) {
  if (data == nullptr || size == 0) return InvalidArgument("draco: empty input");
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(data), size);

  // Asked first because DecodeMeshFromBuffer's error for a point cloud is not telling.
  auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
  if (!type.ok()) return FromDraco(type.status());
  if (type.value() == draco::POINT_CLOUD)
    return InvalidArgument("draco: the data is a point cloud, not a triangle mesh");
  if (type.value() != draco::TRIANGULAR_MESH)
    return InvalidArgument("draco: unknown geometry type");

  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) return FromDraco(decoded.status());
  const std::unique_ptr<draco::Mesh>& in = decoded.value();
  if (!in) return InvalidArgument("draco: decoder returned no mesh");
  // Bytes the decoder did not read are not part of this mesh: a truncated concatenation or a
  // wrong file, better refused than silently dropped.
  if (buffer.remaining_size() > 0)
    return InvalidArgument("draco: " + std::to_string(buffer.remaining_size()) +
                           " bytes after the end of the mesh");

  const draco::PointAttribute* position = in->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (position == nullptr) return InvalidArgument("draco: the mesh has no POSITION attribute");
  if (position->size() > std::numeric_limits<uint32_t>::max())
    return InvalidArgument("draco: too many positions");
  // ConvertValue reads each component as its stored type: a bool byte other than 0 or 1 is
  // undefined behaviour there (found by the fuzzer), and bools are no coordinates anyway.
  if (!IsNumeric(position->data_type()))
    return InvalidArgument("draco: POSITION values are stored as " +
                           std::string(DracoTypeName(position->data_type())) + ", not as numbers");

  Mesh out;
  out.positions.resize(position->size());
  for (uint32_t v = 0; v < out.positions.size(); ++v) {
    float xyz[3];
    // Converts any stored type (quantized ints are already dequantized by the decoder) and
    // zero-fills missing components, e.g. of 2D positions.
    if (!position->ConvertValue<float>(draco::AttributeValueIndex(v), 3, xyz))
      return InvalidArgument("draco: POSITION value " + std::to_string(v) +
                             " cannot be read as float");
    out.positions[v] = glm::vec3(xyz[0], xyz[1], xyz[2]);
  }

  out.triangles.resize(in->num_faces());
  for (draco::FaceIndex f(0); f < in->num_faces(); ++f) {
    const draco::Mesh::Face& face = in->face(f);
    glm::uvec3& tri = out.triangles[f.value()];
    for (int c = 0; c < 3; ++c) {
      if (face[c].value() >= position->indices_map_size() && !position->is_mapping_identity())
        return InvalidArgument("draco: face " + std::to_string(f.value()) +
                               " uses a point outside the POSITION mapping");
      const draco::AttributeValueIndex value = position->mapped_index(face[c]);
      if (value.value() >= position->size())
        return InvalidArgument("draco: face " + std::to_string(f.value()) +
                               " uses a POSITION value out of range");
      tri[c] = value.value();
    }
  }
  return out;
}

}  // namespace voxel::io
