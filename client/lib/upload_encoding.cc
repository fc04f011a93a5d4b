#include "client/lib/upload_encoding.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <unordered_set>
#include <utility>

#include "io/draco_decoding.h"
#include "io/draco_encoding.h"
#include "gpu/mesh_prep.h"

namespace voxel::client {
namespace {

constexpr int kMinAutoBits = 11;  // Draco's default; fewer bits are never worth the risk
constexpr int kMaxBits = 30;      // Draco's limit
constexpr int kBitsStep = 2;      // a quarter of the step per try: few tries, little overshoot

// What the decoded mesh must keep, measured the way the engine will see it.
struct Shape {
  size_t triangles = 0;
  size_t kept = 0;  // after PrepareMesh: valid and non-degenerate once welded
  size_t components = 0;
  bool operator==(const Shape&) const = default;
};

Shape ShapeOf(const Mesh& mesh) {
  const gpu::PreparedMesh prepared =
      gpu::PrepareMesh(mesh, {.grouping = gpu::Grouping::kComponents});
  return {mesh.triangles.size(), prepared.triangles.size(), prepared.groups.size()};
}

// Empty when nothing changed, else what did, for the error message.
std::string Changes(const Shape& in, const Shape& out) {
  std::string what;
  auto add = [&what](const std::string& s) { what += (what.empty() ? "" : ", ") + s; };
  if (out.triangles != in.triangles)
    add(std::to_string(in.triangles) + " faces decode as " + std::to_string(out.triangles));
  else if (out.kept != in.kept)
    add(std::to_string(in.kept) + " non-degenerate faces become " + std::to_string(out.kept));
  if (out.components != in.components)
    add(std::to_string(in.components) + " connected components become " +
        std::to_string(out.components));
  return what;
}

bool FinitePositions(const Mesh& mesh) {
  for (const glm::uvec3& t : mesh.triangles)
    for (int c = 0; c < 3; ++c)
      for (int a = 0; a < 3; ++a)
        if (!std::isfinite(mesh.positions[t[c]][a])) return false;
  return true;
}

StatusOr<std::string> Encode(const Mesh& mesh, bool sequential, int bits) {
  return io::EncodeDracoMesh(mesh, {.sequential = sequential, .quantization_bits = bits});
}

StatusOr<Mesh> DecodeOwn(const std::string& draco) {
  StatusOr<Mesh> mesh =
      io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(draco.data()), draco.size());
  // Our own encoder's output must decode; anything else is a bug, not the user's input.
  if (!mesh.ok()) return Internal("upload encoding: " + mesh.status().message());
  return mesh;
}

// Corner by corner: the sequential encoder keeps the order of faces and of their corners.
double LargestError(const Mesh& in, const Mesh& out) {
  double error = 0.0;
  for (size_t f = 0; f < in.triangles.size(); ++f)
    for (int c = 0; c < 3; ++c) {
      const glm::vec3& a = in.positions[in.triangles[f][c]];
      const glm::vec3& b = out.positions[out.triangles[f][c]];
      for (int k = 0; k < 3; ++k) error = std::max(error, std::abs(double(a[k]) - double(b[k])));
    }
  return error;
}

struct PositionBits {
  size_t operator()(const glm::vec3& p) const {
    uint32_t b[3];
    std::memcpy(b, &p, sizeof(b));
    return (size_t(b[0]) * 0x9E3779B97F4A7C15ull) ^ (size_t(b[1]) * 0xC2B2AE3D27D4EB4Full) ^ b[2];
  }
};
struct SameBits {
  bool operator()(const glm::vec3& a, const glm::vec3& b) const {
    return std::memcmp(&a, &b, sizeof(a)) == 0;
  }
};

// Edgebreaker reorders vertices and faces, so its error cannot be read corner by corner; but
// both encoders quantize with the same grid, so if each of its positions is, bit for bit, one
// that the sequential decode measured, its error is no larger.
bool PositionsAmong(const Mesh& mesh, const Mesh& reference) {
  const std::unordered_set<glm::vec3, PositionBits, SameBits> known(reference.positions.begin(),
                                                                    reference.positions.end());
  for (const glm::uvec3& t : mesh.triangles)
    for (int c = 0; c < 3; ++c)
      if (!known.contains(mesh.positions[t[c]])) return false;
  return true;
}

// The fewest bits whose quantization step, halved (the worst rounding), is under max_error.
int BitsForError(double extent, double max_error) {
  int bits = kMinAutoBits;
  if (!(max_error > 0.0) || !(extent > 0.0)) return bits;
  while (bits < kMaxBits && extent / (std::ldexp(1.0, bits) - 1.0) / 2.0 >= max_error) ++bits;
  return bits;
}

// Edgebreaker is 2-5x smaller than the sequential encoder, but drops degenerate faces (which
// the server counts), so it is used only when its decode keeps the shape.
StatusOr<UploadEncoding> EncodeExact(const Mesh& mesh, const Shape& shape) {
  UploadEncoding exact;
  if (!mesh.triangles.empty()) {  // Draco's Edgebreaker refuses an empty mesh
    ASSIGN_OR_RETURN(exact.draco, Encode(mesh, false, 0));
    ASSIGN_OR_RETURN(const Mesh decoded, DecodeOwn(exact.draco));
    if (!(ShapeOf(decoded) == shape)) exact.draco.clear();
  }
  if (exact.draco.empty()) {
    ASSIGN_OR_RETURN(exact.draco, Encode(mesh, true, 0));
  }
  exact.exact_bytes = exact.draco.size();
  return exact;
}

struct Attempt {
  UploadEncoding encoding;  // the smaller encoding with `bits` that keeps the shape
  std::string changes;      // non-empty: even the sequential decode changed the shape
  bool too_big = false;     // even Edgebreaker is no smaller than `beat`: nothing was checked
};

// `beat` > 0: give up early when the smallest encoding cannot be smaller than that.
StatusOr<Attempt> TryBits(const Mesh& mesh, const Shape& shape, int bits, size_t beat) {
  Attempt attempt;
  ASSIGN_OR_RETURN(std::string edgebreaker, Encode(mesh, false, bits));
  if (beat > 0 && edgebreaker.size() >= beat) {
    attempt.too_big = true;
    return attempt;
  }
  ASSIGN_OR_RETURN(std::string sequential, Encode(mesh, true, bits));
  ASSIGN_OR_RETURN(const Mesh decoded, DecodeOwn(sequential));
  attempt.changes = Changes(shape, ShapeOf(decoded));
  if (!attempt.changes.empty()) return attempt;
  attempt.encoding.position_bits = bits;
  attempt.encoding.max_error = LargestError(mesh, decoded);
  attempt.encoding.draco = std::move(sequential);
  ASSIGN_OR_RETURN(const Mesh other, DecodeOwn(edgebreaker));
  if (edgebreaker.size() < attempt.encoding.draco.size() && ShapeOf(other) == shape &&
      PositionsAmong(other, decoded))
    attempt.encoding.draco = std::move(edgebreaker);
  return attempt;
}

}  // namespace

StatusOr<UploadEncoding> EncodeForUpload(const Mesh& mesh, const UploadEncodingOptions& options) {
  const int requested = options.position_bits;
  if (requested < -1 || requested > kMaxBits)
    return InvalidArgument("position_bits must be -1 (automatic), 0 (exact) or 1.." +
                           std::to_string(kMaxBits) + ", not " + std::to_string(requested));
  const Shape shape = ShapeOf(mesh);
  // Always made: it is the fallback and the size to beat, and its encoding checks the indices.
  ASSIGN_OR_RETURN(UploadEncoding exact, EncodeExact(mesh, shape));
  if (requested == 0 || mesh.triangles.empty()) return exact;

  const bool finite = FinitePositions(mesh);
  if (requested > 0 && !finite)
    return Status(StatusCode::kFailedPrecondition,
                  "position_bits=" + std::to_string(requested) +
                      ": the mesh has non-finite positions, which quantization cannot keep; use 0 "
                      "(exact)");
  if (!finite) return exact;

  if (requested > 0) {
    ASSIGN_OR_RETURN(Attempt attempt, TryBits(mesh, shape, requested, 0));
    if (!attempt.changes.empty())
      return Status(StatusCode::kFailedPrecondition,
                    "position_bits=" + std::to_string(requested) + " changes the mesh (" +
                        attempt.changes + "); use more bits, or 0 for exact positions");
    attempt.encoding.exact_bytes = exact.exact_bytes;
    return std::move(attempt.encoding);
  }

  const glm::dvec3 size = TriangleBounds(mesh).Size();
  const double extent = std::max({size.x, size.y, size.z});
  const bool bounded = options.max_error > 0.0;
  for (int bits = BitsForError(extent, options.max_error);;
       bits = std::min(bits + kBitsStep, kMaxBits)) {
    ASSIGN_OR_RETURN(Attempt attempt, TryBits(mesh, shape, bits, exact.exact_bytes));
    // More bits make every encoding larger: once it is no smaller than exact, exact wins.
    if (attempt.too_big) break;
    if (attempt.changes.empty() && (!bounded || attempt.encoding.max_error < options.max_error)) {
      if (attempt.encoding.draco.size() >= exact.exact_bytes) break;
      attempt.encoding.exact_bytes = exact.exact_bytes;
      return std::move(attempt.encoding);
    }
    if (bits == kMaxBits) break;
  }
  return exact;
}

}  // namespace voxel::client
