#include "io/draco_header.h"

#include <cstring>

namespace voxel::io {
namespace {

// Little-endian reads with a sticky failure flag, so that the parse below reads like the
// bitstream description and checks once at the end.
class Reader {
 public:
  explicit Reader(std::string_view bytes) : bytes_(bytes) {}

  bool ok() const { return ok_; }
  uint8_t U8() {
    if (!Need(1)) return 0;
    return uint8_t(bytes_[at_++]);
  }
  uint16_t U16() {
    const uint16_t low = U8();
    return uint16_t(low | uint16_t(U8()) << 8);
  }
  uint32_t U32() {
    const uint32_t low = U16();
    return low | uint32_t(U16()) << 16;
  }
  // LEB128, at most 5 bytes for 32 bits.
  uint32_t VarU32() {
    uint64_t value = 0;
    for (int shift = 0; shift < 35; shift += 7) {
      const uint8_t byte = U8();
      value |= uint64_t(byte & 0x7f) << shift;
      if ((byte & 0x80) == 0) {
        if (value > UINT32_MAX) ok_ = false;
        return uint32_t(value);
      }
    }
    ok_ = false;
    return 0;
  }
  void Skip(size_t n) {
    if (Need(n)) at_ += n;
  }
  bool Equals(const char* text, size_t n) {
    if (!Need(n)) return false;
    const bool same = std::memcmp(bytes_.data() + at_, text, n) == 0;
    at_ += n;
    return same;
  }

 private:
  bool Need(size_t n) {
    if (!ok_ || bytes_.size() - at_ < n) ok_ = false;
    return ok_;
  }
  std::string_view bytes_;
  size_t at_ = 0;
  bool ok_ = true;
};

// Draco's MetadataDecoder: entries (name: u8 length + bytes; value: varint length + bytes),
// then named sub-metadata, recursively. The depth bound keeps a crafted file from recursing
// deep; Draco itself allows 1000 levels, real files use one or two.
bool SkipMetadataElement(Reader& in, int depth) {
  if (depth > 64) return false;
  const uint32_t entries = in.VarU32();
  for (uint32_t i = 0; i < entries && in.ok(); ++i) {
    in.Skip(in.U8());
    in.Skip(in.VarU32());
  }
  const uint32_t children = in.VarU32();
  for (uint32_t i = 0; i < children && in.ok(); ++i) {
    in.Skip(in.U8());
    if (!SkipMetadataElement(in, depth + 1)) return false;
  }
  return in.ok();
}

bool SkipGeometryMetadata(Reader& in) {
  const uint32_t attributes = in.VarU32();
  for (uint32_t i = 0; i < attributes && in.ok(); ++i) {
    (void)in.VarU32();  // the attribute's unique id
    if (!SkipMetadataElement(in, 0)) return false;
  }
  return SkipMetadataElement(in, 0);
}

constexpr uint8_t kTriangularMesh = 1;
constexpr uint8_t kSequential = 0;
constexpr uint8_t kEdgebreaker = 1;
constexpr uint16_t kMetadataFlag = 0x8000;

// The magic and the bitstream version, the first 7 bytes of every Draco file.
std::optional<DracoVersion> ReadVersion(Reader& in) {
  if (!in.Equals("DRACO", 5)) return std::nullopt;
  DracoVersion version;
  version.major = in.U8();
  version.minor = in.U8();
  if (!in.ok()) return std::nullopt;
  return version;
}

}  // namespace

std::optional<DracoVersion> PeekDracoVersion(std::string_view bytes) {
  Reader in(bytes);
  return ReadVersion(in);
}

std::optional<DracoMeshCounts> PeekDracoMeshCounts(std::string_view bytes) {
  Reader in(bytes);
  const std::optional<DracoVersion> version = ReadVersion(in);
  if (!version) return std::nullopt;
  const int major = version->major, minor = version->minor;
  const uint8_t encoder_type = in.U8();
  const uint8_t method = in.U8();
  const uint16_t flags = in.U16();
  if (!in.ok() || major != 2 || encoder_type != kTriangularMesh) return std::nullopt;
  if ((flags & kMetadataFlag) != 0 && !SkipGeometryMetadata(in)) return std::nullopt;

  DracoMeshCounts counts;
  if (method == kSequential) {
    // Fixed-size counts before 2.2, varints since.
    counts.faces = minor < 2 ? in.U32() : in.VarU32();
    counts.vertices = minor < 2 ? in.U32() : in.VarU32();
  } else if (method == kEdgebreaker) {
    (void)in.U8();                     // the traversal decoder (standard, predictive, valence)
    if (minor < 2) (void)in.VarU32();  // 2.0, 2.1: new vertices before the counts
    counts.vertices = in.VarU32();
    counts.faces = in.VarU32();
  } else {
    return std::nullopt;
  }
  if (!in.ok()) return std::nullopt;
  return counts;
}

}  // namespace voxel::io
