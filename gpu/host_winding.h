// The winding vote's refinement for a backend that votes leak-aware itself and hands the rest
// to the host (the GL backend: its slicemaps carry parities, not crossing counts). A gpu/ file
// so that gpu/gl/ reaches the CPU's refinement (gpu/cpu/crossing_sweep.h) without including it.
#pragma once

#include <array>
#include <vector>

#include <glm/vec3.hpp>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "gpu/mesh_prep.h"
#include "gpu/pass_plan.h"
#include "gpu/slice_backend.h"

namespace voxel::gpu {

class CancelToken;

// RefineSolidByWinding on `solid` (the job's grid, voted leak-aware) with the axes' leak masks
// (MakeColumnMask layout; null or empty where the axis did not leak), rasterizing as GL does
// (`positions`: grid units, float-rounded; 1/256 subpixels) on every hardware thread. Adds to
// *counts. CANCELLED or DEADLINE_EXCEEDED from the token.
Status RefineGlSolidByWinding(const PreparedMesh& mesh, const PassPlan& plan,
                              const std::vector<glm::vec3>& positions, const Grid& grid,
                              const std::array<const BitVolume*, 3>& leaks,
                              const CancelToken& cancel, BitVolume* solid, WindingCounts* counts);

}  // namespace voxel::gpu
