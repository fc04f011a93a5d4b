// Checks a request's options against the server's limits before any work is queued, and turns
// them into the engine's GridOptions and VoxelizeOptions.
//
// RequestOptions mirrors the proto's VoxelizeOptions field by field, with enums as their raw
// wire numbers (proto3 enums are open: a client may send any number). The call reactor copies
// the message into it without judging it, so that every decision lives here and is tested
// without gRPC.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "common/grid.h"
#include "common/status.h"
#include "gpu/voxelizer.h"

namespace voxel::server {

struct RequestOptions {
  uint32_t resolution = 0;
  double voxel_size = 0.0;
  std::optional<Box3> bounds;  // set when the message has `bounds` (its min/max as given)
  uint32_t padding = 0;
  int mode = 0;      // voxelizer.v1.Mode
  int method = 0;    // voxelizer.v1.Method
  int vote = 0;      // voxelizer.v1.Vote
  int grouping = 0;  // voxelizer.v1.Grouping
  bool disable_batching = false;
  bool cubic = false;
  std::string label;
  uint32_t x_begin = 0;
  uint32_t x_end = 0;  // 0: the grid's end
};

struct RequestLimits {
  uint32_t max_resolution = 4096;
  uint64_t max_voxels = uint64_t(1) << 36;  // 4096^3: memory admission is the real bound
};

struct ValidatedOptions {
  GridOptions grid;  // resolution or voxel size, bounds, padding, cubic and the limits
  gpu::VoxelizeOptions engine;
  std::string label;
};

// Longest label kept; labels only go to the log.
constexpr size_t kMaxLabelBytes = 256;

// INVALID_ARGUMENT naming the field ("options.resolution: ...") for: neither or both of
// resolution and voxel_size, resolution over max_resolution, a non-positive or non-finite
// voxel_size, bounds that are non-finite or not min < max on every axis, padding over
// max_resolution, an unknown enum value, a label over kMaxLabelBytes, an x range that is
// empty (x_end set and not above x_begin).
StatusOr<ValidatedOptions> ValidateOptions(const RequestOptions& options,
                                           const RequestLimits& limits);

// FitGrid with the validated options, its messages prefixed "options." where they name an
// option. INVALID_ARGUMENT or RESOURCE_EXHAUSTED (grid over max_voxels) as FitGrid says, and
// INVALID_ARGUMENT for an x range that reaches past the fitted grid's nx slabs.
StatusOr<Grid> FitRequestGrid(const Box3& mesh_bounds, const ValidatedOptions& options);

}  // namespace voxel::server
