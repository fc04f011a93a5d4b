#include "server/request_validation.h"

#include <cmath>
#include <string>

namespace voxel::server {
namespace {

bool Finite(const glm::dvec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

Status UnknownEnum(const char* field, int value) {
  return InvalidArgument(std::string("options.") + field + ": unknown value " +
                         std::to_string(value));
}

}  // namespace

StatusOr<ValidatedOptions> ValidateOptions(const RequestOptions& in, const RequestLimits& limits) {
  ValidatedOptions out;
  const bool has_resolution = in.resolution != 0;
  const bool has_voxel_size = in.voxel_size != 0.0;
  if (has_resolution && has_voxel_size)
    return InvalidArgument("options.resolution: set either resolution or voxel_size, not both");
  if (!has_resolution && !has_voxel_size)
    return InvalidArgument(
        "options.resolution: must be at least 1 (or set voxel_size instead); got 0");
  if (in.resolution > limits.max_resolution)
    return InvalidArgument("options.resolution: " + std::to_string(in.resolution) +
                           " exceeds the server's max_resolution of " +
                           std::to_string(limits.max_resolution));
  if (has_voxel_size && !(in.voxel_size > 0.0 && std::isfinite(in.voxel_size)))
    return InvalidArgument("options.voxel_size: must be a positive finite number");
  if (in.bounds) {
    if (!Finite(in.bounds->min) || !Finite(in.bounds->max))
      return InvalidArgument("options.bounds: coordinates must be finite");
    const glm::dvec3& a = in.bounds->min;
    const glm::dvec3& b = in.bounds->max;
    if (!(a.x < b.x && a.y < b.y && a.z < b.z))
      return InvalidArgument("options.bounds: min must be smaller than max on every axis");
  }
  if (in.padding > limits.max_resolution)
    return InvalidArgument("options.padding: " + std::to_string(in.padding) +
                           " exceeds the server's max_resolution of " +
                           std::to_string(limits.max_resolution));

  // The numbers are the proto's (voxelizer.v1.Mode etc.); the gpu enums list them in order (but
  // for the vote's).
  switch (in.mode) {
    case 0: out.engine.mode = gpu::Mode::kSolid; break;
    case 1: out.engine.mode = gpu::Mode::kSurface; break;
    case 2: out.engine.mode = gpu::Mode::kSolidAndSurface; break;
    default: return UnknownEnum("mode", in.mode);
  }
  switch (in.method) {
    case 0: out.engine.method = gpu::Method::kGrouped; break;
    case 1: out.engine.method = gpu::Method::kTraditional; break;
    case 2: out.engine.method = gpu::Method::kAxisX; break;
    case 3: out.engine.method = gpu::Method::kAxisY; break;
    case 4: out.engine.method = gpu::Method::kAxisZ; break;
    default: return UnknownEnum("method", in.method);
  }
  switch (in.vote) {
    case 0: out.engine.vote = gpu::Vote::kLeakAware; break;
    case 1: out.engine.vote = gpu::Vote::kPlain; break;
    case 2: out.engine.vote = gpu::Vote::kWinding; break;
    default: return UnknownEnum("vote", in.vote);
  }
  switch (in.grouping) {
    case 0: out.engine.grouping = gpu::Grouping::kAdaptive; break;
    case 1: out.engine.grouping = gpu::Grouping::kComponents; break;
    default: return UnknownEnum("grouping", in.grouping);
  }
  out.engine.batching = !in.disable_batching;
  if (in.label.size() > kMaxLabelBytes)
    return InvalidArgument("options.label: longer than " + std::to_string(kMaxLabelBytes) +
                           " bytes");
  out.label = in.label;

  out.grid.resolution = in.resolution;
  out.grid.voxel_size = in.voxel_size;
  out.grid.bounds = in.bounds;
  if (out.grid.bounds) out.grid.bounds->empty = false;
  out.grid.padding = in.padding;
  out.grid.cubic = in.cubic;
  out.grid.max_dim = limits.max_resolution;
  out.grid.max_voxels = limits.max_voxels;
  if (in.x_end != 0 && in.x_end <= in.x_begin)
    return InvalidArgument("options.x_end: the range [" + std::to_string(in.x_begin) + ", " +
                           std::to_string(in.x_end) + ") is empty; x_end must be above x_begin "
                           "(or 0 for the grid's end)");
  out.engine.x_begin = in.x_begin;
  out.engine.x_end = in.x_end == 0 ? UINT32_MAX : in.x_end;
  return out;
}

StatusOr<Grid> FitRequestGrid(const Box3& mesh_bounds, const ValidatedOptions& options) {
  StatusOr<Grid> grid = FitGrid(mesh_bounds, options.grid);
  if (grid.ok()) {
    const uint32_t nx = grid->dims.x;
    const uint32_t x_begin = options.engine.x_begin, x_end = options.engine.x_end;
    const std::string dims = std::to_string(nx) + "x" + std::to_string(grid->dims.y) + "x" +
                             std::to_string(grid->dims.z);
    if (x_end != UINT32_MAX && x_end > nx)
      return InvalidArgument("options.x_end: " + std::to_string(x_end) + " is past the grid's " +
                             std::to_string(nx) + " x slabs (grid " + dims + ")");
    if (x_begin >= nx)
      return InvalidArgument("options.x_begin: " + std::to_string(x_begin) + " is past the grid's " +
                             std::to_string(nx) + " x slabs (grid " + dims + ")");
    return grid;
  }
  const std::string& message = grid.status().message();
  for (const char* option : {"resolution:", "voxel_size:", "bounds:"})
    if (message.rfind(option, 0) == 0)
      return Status(grid.status().code(), "options." + message);
  return grid.status();
}

}  // namespace voxel::server
