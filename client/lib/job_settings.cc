#include "client/lib/job_settings.h"

namespace voxel::client {

namespace v1 = ::voxelizer::v1;

namespace {

// proto3 `string` fields must hold UTF-8: protobuf for Go, Java or Python refuses to parse a
// message that breaks this, and C++ logs an error for each one. Labels are file paths, which on
// Linux may be any bytes: invalid sequences become '?'.
std::string ValidUtf8(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = uint8_t(text[i]);
    const size_t length = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
    bool valid = length > 0 && i + length <= text.size();
    for (size_t k = 1; valid && k < length; ++k) valid = (uint8_t(text[i + k]) & 0xC0) == 0x80;
    if (valid && length > 1) {
      // Overlong forms, surrogates and code points past U+10FFFF are invalid UTF-8 too.
      uint32_t cp = c & (0x7F >> length);
      for (size_t k = 1; k < length; ++k) cp = (cp << 6) | (uint8_t(text[i + k]) & 0x3F);
      static constexpr uint32_t kMin[] = {0, 0, 0x80, 0x800, 0x10000};
      valid = cp >= kMin[length] && cp <= 0x10FFFF && !(cp >= 0xD800 && cp <= 0xDFFF);
    }
    if (valid) {
      out.append(text, i, length);
      i += length;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

}  // namespace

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
  switch (e.vote) {
    case gpu::Vote::kWinding: o.set_vote(v1::VOTE_WINDING); break;
    case gpu::Vote::kLeakAware: o.set_vote(v1::VOTE_LEAK_AWARE); break;
    case gpu::Vote::kPlain: o.set_vote(v1::VOTE_PLAIN); break;
  }
  o.set_grouping(e.grouping == gpu::Grouping::kComponents ? v1::GROUPING_COMPONENTS
                                                          : v1::GROUPING_ADAPTIVE);
  o.set_label(ValidUtf8(label));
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
