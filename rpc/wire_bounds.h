// The proto's Bounds as our Box3, for both ends of the wire: the server validates it, the
// client fits the grid a server will fit (a split job cuts its ranges from it).
#pragma once

#include "common/grid.h"
#include "voxelizer/v1/voxelizer.pb.h"

namespace voxel::rpc {

// Corners as given (not ordered or checked: request validation judges them), not empty.
Box3 BoundsFromWire(const voxelizer::v1::Bounds& bounds);

}  // namespace voxel::rpc
