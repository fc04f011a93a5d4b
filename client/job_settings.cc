#include "client/job_settings.h"

namespace voxel::client {

namespace v1 = ::voxelizer::v1;

v1::VoxelizeOptions ToWireOptions(const JobSettings& settings, const std::string& label) {
  v1::VoxelizeOptions o;
  o.set_resolution(settings.resolution);
  o.set_voxel_size(settings.voxel_size);
  if (settings.bounds) {
    v1::Bounds* b = o.mutable_bounds();
    b->mutable_min()->set_x(settings.bounds->min.x);
    b->mutable_min()->set_y(settings.bounds->min.y);
    b->mutable_min()->set_z(settings.bounds->min.z);
    b->mutable_max()->set_x(settings.bounds->max.x);
    b->mutable_max()->set_y(settings.bounds->max.y);
    b->mutable_max()->set_z(settings.bounds->max.z);
  }
  o.set_padding(settings.padding);
  o.set_cubic(settings.cubic);
  const gpu::VoxelizeOptions& e = settings.engine;
  o.set_disable_batching(!e.batching);
  switch (e.mode) {
    case gpu::Mode::kSolid: o.set_mode(v1::MODE_SOLID); break;
    case gpu::Mode::kSurface: o.set_mode(v1::MODE_SURFACE); break;
    case gpu::Mode::kSolidAndSurface: o.set_mode(v1::MODE_SOLID_AND_SURFACE); break;
  }
  switch (e.method) {
    case gpu::Method::kGrouped: o.set_method(v1::METHOD_GROUPED); break;
    case gpu::Method::kTraditional: o.set_method(v1::METHOD_TRADITIONAL); break;
    case gpu::Method::kAxisX: o.set_method(v1::METHOD_AXIS_X); break;
    case gpu::Method::kAxisY: o.set_method(v1::METHOD_AXIS_Y); break;
    case gpu::Method::kAxisZ: o.set_method(v1::METHOD_AXIS_Z); break;
  }
  o.set_vote(e.vote == gpu::Vote::kPlain ? v1::VOTE_PLAIN : v1::VOTE_LEAK_AWARE);
  o.set_grouping(e.grouping == gpu::Grouping::kComponents ? v1::GROUPING_COMPONENTS
                                                          : v1::GROUPING_ADAPTIVE);
  o.set_label(label);
  return o;
}

GridOptions ToGridOptions(const JobSettings& settings) {
  GridOptions g;
  g.resolution = settings.resolution;
  g.voxel_size = settings.voxel_size;
  g.bounds = settings.bounds;
  g.padding = settings.padding;
  g.cubic = settings.cubic;
  return g;
}

}  // namespace voxel::client
