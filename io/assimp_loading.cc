#include "io/assimp_loading.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <new>
#include <unordered_set>
#include <utility>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>

#include "io/assimp_hazards.h"

namespace voxel::io {
namespace {

// Assimp's own "Unable to open file" would not tell a missing file from an unreadable one.
StatusOr<uint64_t> ReadableFileSize(const std::string& path) {
  struct stat info;
  if (stat(path.c_str(), &info) != 0) {
    const int err = errno;
    const std::string message = "cannot open " + path + ": " + std::strerror(err);
    if (err == ENOENT || err == ENOTDIR) return NotFound(message);
    return InvalidArgument(message);
  }
  if (!S_ISREG(info.st_mode))
    return InvalidArgument("cannot read " + path + ": not a regular file");
  return uint64_t(info.st_size);
}

// Assimp's Triangulate asserts (aborting the process) when a mesh's mPrimitiveTypes does not
// match its faces, which broken PLY files produce: faces with no index. The types are set from
// the faces themselves; a mesh with only empty faces is called POINT, which Triangulate skips.
// Returns whether any mesh has polygons to triangulate.
bool FixPrimitiveTypes(aiScene& scene) {
  bool polygons = false;
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    aiMesh* mesh = scene.mMeshes[m];
    if (mesh == nullptr) continue;
    unsigned types = 0;
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const unsigned n = mesh->mFaces[f].mNumIndices;
      if (n == 0) continue;
      types |= n == 1   ? aiPrimitiveType_POINT
               : n == 2 ? aiPrimitiveType_LINE
               : n == 3 ? aiPrimitiveType_TRIANGLE
                        : aiPrimitiveType_POLYGON;
    }
    mesh->mPrimitiveTypes = types != 0 ? types : unsigned(aiPrimitiveType_POINT);
    polygons |= (types & aiPrimitiveType_POLYGON) != 0;
  }
  return polygons;
}

// aiMatrix4x4 is row-major; glm is column-major. Doubles so that an identity chain leaves the
// file's floats bit-exact and long chains do not accumulate float rounding.
glm::dmat4 ToGlm(const aiMatrix4x4& m) {
  glm::dmat4 out;
  for (int row = 0; row < 4; ++row)
    for (int col = 0; col < 4; ++col) out[col][row] = double(m[row][col]);
  return out;
}

struct Skipped {
  uint64_t points = 0;
  uint64_t lines = 0;
};

uint64_t TriangleCount(const aiMesh& mesh, Skipped* skipped) {
  uint64_t triangles = 0;
  for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
    const unsigned n = mesh.mFaces[f].mNumIndices;
    if (n == 3) ++triangles;
    if (skipped != nullptr && n == 1) ++skipped->points;
    if (skipped != nullptr && n == 2) ++skipped->lines;
  }
  return triangles;
}

class SceneMerger {
 public:
  SceneMerger(const aiScene& scene, const std::string& path) : scene_(scene), path_(path) {}

  StatusOr<Mesh> Merge() {
    // An explicit stack: node trees from hostile files may be deep enough to overflow recursion.
    std::vector<std::pair<const aiNode*, glm::dmat4>> stack;
    stack.emplace_back(scene_.mRootNode, ToGlm(scene_.mRootNode->mTransformation));
    std::unordered_set<const aiNode*> visited;
    while (!stack.empty()) {
      const auto [node, transform] = stack.back();
      stack.pop_back();
      // Assimp builds a tree, but a broken importer handed a cyclic file must not loop forever.
      if (!visited.insert(node).second)
        return InvalidArgument("cannot load " + path_ + ": the node graph has a cycle");
      for (unsigned i = 0; i < node->mNumMeshes; ++i) {
        const unsigned index = node->mMeshes[i];
        if (index >= scene_.mNumMeshes || scene_.mMeshes[index] == nullptr)
          return InvalidArgument("cannot load " + path_ + ": node refers to a missing mesh");
        RETURN_IF_ERROR(Append(*scene_.mMeshes[index], transform));
      }
      for (unsigned c = 0; c < node->mNumChildren; ++c)
        if (node->mChildren[c] != nullptr)
          stack.emplace_back(node->mChildren[c],
                             transform * ToGlm(node->mChildren[c]->mTransformation));
    }
    if (mesh_.triangles.empty()) {
      // Counted over the scene's meshes, not per instance: this is what the file holds.
      Skipped skipped;
      for (unsigned m = 0; m < scene_.mNumMeshes; ++m)
        if (scene_.mMeshes[m] != nullptr) TriangleCount(*scene_.mMeshes[m], &skipped);
      return InvalidArgument("cannot load " + path_ + ": no triangles (" +
                             std::to_string(skipped.points) + " points and " +
                             std::to_string(skipped.lines) + " lines skipped)");
    }
    return std::move(mesh_);
  }

 private:
  Status Append(const aiMesh& in, const glm::dmat4& transform) {
    const uint64_t triangles = TriangleCount(in, nullptr);
    if (triangles == 0 || in.mVertices == nullptr) return Status::Ok();
    const uint64_t base = mesh_.positions.size();
    if (base + in.mNumVertices > std::numeric_limits<uint32_t>::max())
      return InvalidArgument("cannot load " + path_ + ": more than 2^32 vertices in the scene");
    mesh_.positions.reserve(base + in.mNumVertices);
    for (unsigned v = 0; v < in.mNumVertices; ++v) {
      const aiVector3D& p = in.mVertices[v];
      const glm::dvec4 q = transform * glm::dvec4(p.x, p.y, p.z, 1.0);
      mesh_.positions.emplace_back(float(q.x), float(q.y), float(q.z));
    }
    mesh_.triangles.reserve(mesh_.triangles.size() + triangles);
    for (unsigned f = 0; f < in.mNumFaces; ++f) {
      const aiFace& face = in.mFaces[f];
      if (face.mNumIndices != 3) continue;
      glm::uvec3 t;
      for (int c = 0; c < 3; ++c) {
        // ValidateDataStructure already checks this; it is cheap to not depend on it.
        if (face.mIndices[c] >= in.mNumVertices)
          return InvalidArgument("cannot load " + path_ + ": face index out of range");
        t[c] = uint32_t(base + face.mIndices[c]);
      }
      mesh_.triangles.push_back(t);
    }
    return Status::Ok();
  }

  const aiScene& scene_;
  const std::string& path_;
  Mesh mesh_;
};

StatusOr<Mesh> Load(const std::string& path) {
  ASSIGN_OR_RETURN(const uint64_t file_size, ReadableFileSize(path));
  RETURN_IF_ERROR(CheckAssimpHazards(path, file_size));
  // Assimp's logger is left as it is by default, the silent NullLogger: errors come back in
  // the returned status, and nothing else here is worth a line on the user's terminal.
  Assimp::Importer importer;
  // The voxel axes should be the file's axes, as for every other format we read.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  // Some importers invent a mesh to visualize a bone hierarchy; that is not geometry.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_NO_SKELETON_MESHES, true);
  // Only triangulation changes geometry. Deliberately absent: JoinIdenticalVertices (PrepareMesh
  // welds exactly itself), FindDegenerates (the engine counts degenerates), OptimizeMeshes and
  // PreTransformVertices (the node walk below applies transforms without regrouping meshes).
  // ValidateDataStructure rejects out-of-range indices and the like from hostile files; it runs
  // on the import, and Triangulate only after FixPrimitiveTypes.
  const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
  if (scene == nullptr)
    return InvalidArgument("cannot load " + path + ": " + importer.GetErrorString());
  // The importer owns the scene and allocated it mutable; GetScene() is only const by API.
  if (FixPrimitiveTypes(*const_cast<aiScene*>(scene))) {
    scene = importer.ApplyPostProcessing(aiProcess_Triangulate);
    if (scene == nullptr)
      return InvalidArgument("cannot load " + path + ": " + importer.GetErrorString());
  }
  if (scene->mRootNode == nullptr)
    return InvalidArgument("cannot load " + path + ": no triangles (the scene has no nodes)");
  return SceneMerger(*scene, path).Merge();
}

}  // namespace

StatusOr<Mesh> LoadWithAssimp(const std::string& path) {
  // No exception may leave a loader; Assimp catches its own, so these come from allocation.
  try {
    return Load(path);
  } catch (const std::bad_alloc&) {
    return ResourceExhausted("cannot load " + path + ": out of memory");
  } catch (const std::exception& e) {
    return InvalidArgument("cannot load " + path + ": " + e.what());
  }
}

}  // namespace voxel::io
