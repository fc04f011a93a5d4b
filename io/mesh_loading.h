// Reading a mesh file from disk into a triangle soup, by extension: OBJ and Draco ourselves,
// the other formats through Assimp (client/assimp_loading.h).
#pragma once

#include <string>
#include <string_view>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel::io {

// Chooses the format by the extension (case-insensitive): ".obj" (ParseObj below), ".drc"
// (Draco), or one of the others in MeshExtensionsList() (LoadWithAssimp).
// Errors: NOT_FOUND (no such file), INVALID_ARGUMENT (unsupported extension, unreadable or
// malformed content; messages name the file, OBJ messages the line too).
StatusOr<Mesh> LoadMesh(const std::string& path);

// Whether LoadMesh knows the path's extension (case-insensitive); the file is not touched.
bool IsMeshPath(const std::string& path);

// Whether the path names a Draco file (".drc", any case): uploads send those as they are.
bool IsDracoPath(const std::string& path);

// The whole file. NOT_FOUND (no such file), INVALID_ARGUMENT (not a regular file, unreadable),
// naming the path.
StatusOr<std::string> ReadFileBytes(const std::string& path);

// The extensions LoadMesh reads, space-separated (".obj .ply ... .drc"), for help texts.
std::string_view MeshExtensionsList();

// The OBJ parser behind LoadMesh: `v x y z` and `f` lines; corners `i`, `i/t`, `i//n`,
// `i/t/n`; negative indices count back from the last vertex read; polygons become triangle
// fans; every other line is ignored. `source` names the text in error messages.
StatusOr<Mesh> ParseObj(std::string_view text, std::string_view source);

}  // namespace voxel::io
