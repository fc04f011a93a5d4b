#include "rpc/wire_bounds.h"

namespace voxel::rpc {

Box3 BoundsFromWire(const voxelizer::v1::Bounds& bounds) {
  Box3 box;
  box.min = {bounds.min().x(), bounds.min().y(), bounds.min().z()};
  box.max = {bounds.max().x(), bounds.max().y(), bounds.max().z()};
  box.empty = false;
  return box;
}

}  // namespace voxel::rpc
