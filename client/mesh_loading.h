// Reading a mesh file from disk into a triangle soup, by extension: .obj or .drc.
#pragma once

#include <string>
#include <string_view>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel::client {

// Chooses the format by the extension (case-insensitive): ".obj" or ".drc".
// Errors: NOT_FOUND (no such file), INVALID_ARGUMENT (unknown extension, unreadable or
// malformed content; OBJ messages name the file and line).
StatusOr<Mesh> LoadMesh(const std::string& path);

// The OBJ parser behind LoadMesh: `v x y z` and `f` lines; corners `i`, `i/t`, `i//n`,
// `i/t/n`; negative indices count back from the last vertex read; polygons become triangle
// fans; every other line is ignored. `source` names the text in error messages.
StatusOr<Mesh> ParseObj(std::string_view text, std::string_view source);

}  // namespace voxel::client
