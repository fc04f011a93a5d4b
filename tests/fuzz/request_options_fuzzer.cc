// libFuzzer target: a VoxelizeRequest message's bytes through the same path the call takes:
// protobuf parse, the copy into RequestOptions, validation against the limits, grid fitting
// around a fixed mesh box. Errors must be INVALID_ARGUMENT or RESOURCE_EXHAUSTED; a grid that
// fits must respect the limits.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "common/grid.h"
#include "server/request_validation.h"
#include "server/wire_options.h"
#include "voxelizer/v1/voxelizer.pb.h"

namespace {

bool Expected(const voxel::Status& s) {
  return s.code() == voxel::StatusCode::kInvalidArgument ||
         s.code() == voxel::StatusCode::kResourceExhausted;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  voxelizer::v1::VoxelizeRequest request;
  if (!request.ParseFromArray(data, int(size)) || !request.has_options()) return 0;
  voxel::server::RequestLimits limits;
  limits.max_resolution = 512;
  limits.max_voxels = uint64_t(1) << 24;
  const voxel::server::RequestOptions options = voxel::server::FromWireOptions(request.options());
  voxel::StatusOr<voxel::server::ValidatedOptions> validated = voxel::server::ValidateOptions(options, limits);
  if (!validated.ok()) {
    if (!Expected(validated.status())) std::abort();
    return 0;
  }
  voxel::Box3 mesh_box;
  mesh_box.Extend(glm::dvec3(-1.0, -0.5, 0.0));
  mesh_box.Extend(glm::dvec3(2.0, 0.75, 0.001));
  voxel::StatusOr<voxel::Grid> grid = voxel::server::FitRequestGrid(mesh_box, validated.value());
  if (!grid.ok()) {
    if (!Expected(grid.status())) std::abort();
    return 0;
  }
  if (grid->VoxelCount() > limits.max_voxels || grid->VoxelCount() == 0) std::abort();
  if (!(grid->voxel_size > 0.0)) std::abort();
  return 0;
}
