// The winding vote's refinement for a solid voted leak-aware pass by pass or on the device (the
// GL backend, and the CPU backend driven pass by pass): the slicemaps carry parities, not
// crossing counts, so the CPU refines, rasterizing the Y columns as the backend does. A gpu/
// file so that gpu/gl/ and the engine reach the CPU's refinement (gpu/cpu/crossing_sweep.h)
// without including gpu/cpu/.
#pragma once

#include <array>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "gpu/mesh_prep.h"
#include "gpu/pass_plan.h"
#include "gpu/slice_backend.h"

namespace voxel::gpu {

class CancelToken;

// RefineSolidByWinding on `solid` (the job's grid, voted leak-aware) with the axes' leak masks
// (MakeColumnMask layout; null or empty where the axis did not leak), on every hardware thread.
// The mesh is rasterized as the backend does: with `exact_geometry` (SliceBackend::
// ExactGeometry) from double positions at 1/65536 subpixels, else as GL takes it (float, 1/256).
// Adds to *counts. CANCELLED or DEADLINE_EXCEEDED from the token.
Status RefineSolidOnHost(const PreparedMesh& mesh, const PassPlan& plan, const Grid& grid,
                         bool exact_geometry, const std::array<const BitVolume*, 3>& leaks,
                         const CancelToken& cancel, BitVolume* solid, WindingCounts* counts);

}  // namespace voxel::gpu
