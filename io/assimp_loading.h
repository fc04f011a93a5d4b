// Reading the mesh formats we do not parse ourselves (PLY, STL, OFF, glTF, FBX, Collada, 3DS)
// through Assimp, into one triangle soup. Assimp's headers stay inside the .cc.
#pragma once

#include <string>

#include "common/mesh.h"
#include "common/status.h"

namespace voxel::io {

// Every mesh of every node, with the node's accumulated transform applied (an instanced mesh
// appears once per node that uses it), merged into one soup. Polygons are triangulated; nothing
// else is changed: no welding, no degenerate removal (the engine counts and drops those itself),
// and no up-axis conversion (Collada's up_axis is ignored, so the axes are the file's own).
// Point and line primitives are skipped.
// Errors: NOT_FOUND (no such file); INVALID_ARGUMENT naming the file for content Assimp cannot
// read (with Assimp's message), a scene without triangles (saying how many points and lines
// were skipped), or more vertices than 32-bit indices can address; RESOURCE_EXHAUSTED when the
// merged soup does not fit in memory.
StatusOr<Mesh> LoadWithAssimp(const std::string& path);

}  // namespace voxel::io
