#include "io/mesh_loading.h"

#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "io/assimp_loading.h"
#include "io/draco_decoding.h"

namespace voxel::io {
namespace {

// Read by Assimp. FBX has no test of ours: a binary FBX cannot reasonably be written by hand.
constexpr std::array<std::string_view, 8> kAssimpExtensions = {".ply", ".stl", ".off", ".gltf",
                                                               ".glb", ".fbx", ".dae", ".3ds"};

bool IsAssimpExtension(std::string_view ext) {
  return std::find(kAssimpExtensions.begin(), kAssimpExtensions.end(), ext) !=
         kAssimpExtensions.end();
}


std::string LowerExtension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  for (char& c : ext)
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  return ext;
}

bool IsBlank(char c) {
  return c == ' ' || c == '\t' || c == '\v' || c == '\f';
}

const char* SkipBlanks(const char* p, const char* end) {
  while (p < end && IsBlank(*p)) ++p;
  return p;
}

const char* TokenEnd(const char* p, const char* end) {
  while (p < end && !IsBlank(*p)) ++p;
  return p;
}

// from_chars rejects a leading '+', which some exporters write.
template <typename T>
std::from_chars_result ParseNumber(const char* p, const char* end, T& value) {
  if (p < end && *p == '+' && p + 1 < end && *(p + 1) != '-') ++p;
  return std::from_chars(p, end, value);
}

class ObjParser {
 public:
  explicit ObjParser(std::string_view source) : source_(source) {}

  StatusOr<Mesh> Parse(std::string_view text) {
    const char* p = text.data();
    const char* const end = p + text.size();
    while (p < end) {
      ++line_;
      const char* eol = static_cast<const char*>(std::memchr(p, '\n', size_t(end - p)));
      if (eol == nullptr) eol = end;
      const char* line_end = eol;
      if (const void* hash = std::memchr(p, '#', size_t(line_end - p)))
        line_end = static_cast<const char*>(hash);
      while (line_end > p && (line_end[-1] == '\r' || IsBlank(line_end[-1]))) --line_end;
      const char* q = SkipBlanks(p, line_end);
      const char* keyword_end = TokenEnd(q, line_end);
      if (keyword_end - q == 1 && *q == 'v') RETURN_IF_ERROR(ParseVertex(keyword_end, line_end));
      if (keyword_end - q == 1 && *q == 'f') RETURN_IF_ERROR(ParseFace(keyword_end, line_end));
      p = eol + 1;
    }
    // Positive indices are checked only now: a few writers put faces before their vertices.
    if (max_index_ > mesh_.positions.size())
      return Error(max_index_line_, "vertex index " + std::to_string(max_index_) +
                                        " is out of range (the file has " +
                                        std::to_string(mesh_.positions.size()) + " vertices)");
    return std::move(mesh_);
  }

 private:
  Status Error(uint64_t line, const std::string& what) const {
    return InvalidArgument(std::string(source_) + ":" + std::to_string(line) + ": " + what);
  }

  Status ParseVertex(const char* p, const char* end) {
    float xyz[3];
    for (float& c : xyz) {
      p = SkipBlanks(p, end);
      const char* token_end = TokenEnd(p, end);
      if (p == token_end) return Error(line_, "vertex needs three coordinates");
      auto [next, ec] = ParseNumber(p, token_end, c);
      if (ec != std::errc() || next != token_end)
        return Error(line_, "bad vertex coordinate '" + std::string(p, token_end) + "'");
      p = token_end;
    }
    if (mesh_.positions.size() >= std::numeric_limits<uint32_t>::max())
      return Error(line_, "too many vertices");
    mesh_.positions.emplace_back(xyz[0], xyz[1], xyz[2]);
    return Status::Ok();
  }

  Status ParseFace(const char* p, const char* end) {
    corners_.clear();
    while ((p = SkipBlanks(p, end)) < end) {
      const char* token_end = TokenEnd(p, end);
      const std::string_view token(p, size_t(token_end - p));
      int64_t index = 0;
      auto [next, ec] = ParseNumber(p, token_end, index);
      if (ec != std::errc())
        return Error(line_,
                     "face corner '" + std::string(token) + "' does not start with a vertex index");
      // The texture and normal indices are not used, but a corner must still be well formed.
      for (int part = 0; part < 2 && next < token_end && *next == '/'; ++part) {
        ++next;
        int64_t ignored = 0;
        if (next < token_end && *next != '/') {
          auto r = ParseNumber(next, token_end, ignored);
          if (r.ec != std::errc()) break;
          next = r.ptr;
        }
      }
      if (next != token_end)
        return Error(line_, "malformed face corner '" + std::string(token) + "'");
      RETURN_IF_ERROR(AddCorner(index, token));
      p = token_end;
    }
    if (corners_.size() < 3)
      return Error(line_, "face needs at least 3 corners, has " + std::to_string(corners_.size()));
    for (size_t i = 1; i + 1 < corners_.size(); ++i)
      mesh_.triangles.emplace_back(corners_[0], corners_[i], corners_[i + 1]);
    return Status::Ok();
  }

  Status AddCorner(int64_t index, std::string_view token) {
    if (index == 0)
      return Error(line_, "vertex index 0 in '" + std::string(token) + "' (OBJ counts from 1)");
    if (index < 0) {
      // Relative to the vertices read so far, so it can be resolved right away.
      const int64_t resolved = int64_t(mesh_.positions.size()) + index;
      if (resolved < 0)
        return Error(line_, "relative vertex index " + std::to_string(index) +
                                " reaches before the first vertex (" +
                                std::to_string(mesh_.positions.size()) + " read so far)");
      corners_.push_back(uint32_t(resolved));
      return Status::Ok();
    }
    if (uint64_t(index) > std::numeric_limits<uint32_t>::max())
      return Error(line_, "vertex index " + std::to_string(index) + " is out of range");
    if (uint64_t(index) > max_index_) {
      max_index_ = uint64_t(index);
      max_index_line_ = line_;
    }
    corners_.push_back(uint32_t(index - 1));
    return Status::Ok();
  }

  std::string_view source_;
  Mesh mesh_;
  std::vector<uint32_t> corners_;
  uint64_t line_ = 0;
  uint64_t max_index_ = 0;
  uint64_t max_index_line_ = 0;
};

}  // namespace

StatusOr<Mesh> ParseObj(std::string_view text, std::string_view source) {
  return ObjParser(source).Parse(text);
}

bool IsMeshPath(const std::string& path) {
  const std::string ext = LowerExtension(path);
  return ext == ".obj" || ext == ".drc" || IsAssimpExtension(ext);
}

std::string_view MeshExtensionsList() {
  return ".obj .ply .stl .off .gltf .glb .fbx .dae .3ds .drc";
}

StatusOr<std::string> ReadFileBytes(const std::string& path) {
  std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) {
    const int err = errno;
    std::string message = "cannot open " + path + ": " + std::strerror(err);
    if (err == ENOENT || err == ENOTDIR) return NotFound(message);
    return InvalidArgument(message);
  }
  struct stat info;
  // fopen succeeds on a directory; reading it would fail with a less helpful message.
  if (fstat(fileno(file.get()), &info) != 0 || !S_ISREG(info.st_mode))
    return InvalidArgument("cannot read " + path + ": not a regular file");
  std::string bytes(size_t(info.st_size), '\0');
  const size_t got = std::fread(bytes.data(), 1, bytes.size(), file.get());
  if (got != bytes.size() || std::ferror(file.get()))
    return InvalidArgument("cannot read " + path + ": " + std::strerror(errno));
  return bytes;
}

bool IsDracoPath(const std::string& path) { return LowerExtension(path) == ".drc"; }

StatusOr<Mesh> LoadMesh(const std::string& path) {
  const std::string ext = LowerExtension(path);
  if (IsAssimpExtension(ext)) return LoadWithAssimp(path);
  if (ext != ".obj" && ext != ".drc")
    return InvalidArgument("cannot load " + path + ": " +
                           (ext.empty() ? "no extension" : "unsupported mesh format '" + ext + "'") +
                           " (known: " + std::string(MeshExtensionsList()) + ")");
  ASSIGN_OR_RETURN(const std::string bytes, ReadFileBytes(path));
  if (ext == ".obj") return ParseObj(bytes, path);
  StatusOr<Mesh> mesh =
      DecodeDracoMesh(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  if (!mesh.ok()) return Status(mesh.status().code(), path + ": " + mesh.status().message());
  return mesh;
}

}  // namespace voxel::io
