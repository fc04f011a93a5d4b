// A UV sphere: the analytic closed shape of many tests, and the server workers' warm-up job.
#pragma once

#include <cstdint>

#include <glm/vec3.hpp>

#include "common/mesh.h"

namespace voxel {

// Poles are single vertices; `segments` around z (>= 3), `rings` from pole to pole (>= 2).
// 2 * segments * (rings - 1) triangles.
Mesh MakeUvSphere(const glm::dvec3& center, double radius, uint32_t segments, uint32_t rings);

}  // namespace voxel
