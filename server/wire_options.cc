#include "server/wire_options.h"

namespace voxel::server {

RequestOptions FromWireOptions(const voxelizer::v1::VoxelizeOptions& in) {
  RequestOptions out;
  out.resolution = in.resolution();
  out.voxel_size = in.voxel_size();
  if (in.has_bounds()) {
    Box3 box;
    box.min = {in.bounds().min().x(), in.bounds().min().y(), in.bounds().min().z()};
    box.max = {in.bounds().max().x(), in.bounds().max().y(), in.bounds().max().z()};
    box.empty = false;
    out.bounds = box;
  }
  out.padding = in.padding();
  out.mode = int(in.mode());
  out.method = int(in.method());
  out.vote = int(in.vote());
  out.grouping = int(in.grouping());
  out.disable_batching = in.disable_batching();
  out.cubic = in.cubic();
  out.label = in.label();
  return out;
}

}  // namespace voxel::server
