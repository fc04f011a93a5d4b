#include "server/wire_options.h"

#include "rpc/wire_bounds.h"

namespace voxel::server {

RequestOptions FromWireOptions(const voxelizer::v1::VoxelizeOptions& in) {
  RequestOptions out;
  out.resolution = in.resolution();
  out.voxel_size = in.voxel_size();
  if (in.has_bounds()) out.bounds = rpc::BoundsFromWire(in.bounds());
  out.padding = in.padding();
  out.mode = int(in.mode());
  out.method = int(in.method());
  out.vote = int(in.vote());
  out.grouping = int(in.grouping());
  out.disable_batching = in.disable_batching();
  out.cubic = in.cubic();
  out.label = in.label();
  out.x_begin = in.x_begin();
  out.x_end = in.x_end();
  return out;
}

}  // namespace voxel::server
