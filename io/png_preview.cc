#include "io/png_preview.h"

#include <png.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "io/atomic_file.h"
#include "io/volume_formats.h"
#include "io/volume_stream_writer.h"

namespace voxel::io {
namespace {

constexpr uint32_t kGap = 2;
constexpr uint32_t kMaxSide = 2048;
constexpr uint32_t kMinPanel = 256;
constexpr uint32_t kNoHit = std::numeric_limits<uint32_t>::max();

// Depth of the first solid voxel along each ray (kNoHit if none), in image order: row 0 on top.
// Pooled as it is filled: with k > 1 each pixel covers a k x k block of rays and keeps the
// nearest hit among them.
struct Panel {
  uint32_t width = 0, height = 0;  // pooled
  uint32_t depth_range = 1;        // voxels along the ray, for shading
  bool slice = false;
  uint32_t pool = 1;
  std::vector<uint32_t> depth;

  Panel(uint32_t rays_wide, uint32_t rays_high, uint32_t range, bool is_slice, uint32_t k)
      : width((rays_wide + k - 1) / k), height((rays_high + k - 1) / k), depth_range(range),
        slice(is_slice), pool(k), depth(size_t(width) * height, kNoHit) {}
  uint32_t at(uint32_t col, uint32_t row) const { return depth[size_t(row) * width + col]; }
  // Ray (col, row) meets its first solid voxel at `d`.
  void Hit(uint32_t col, uint32_t row, uint32_t d) {
    uint32_t& o = depth[size_t(row / pool) * width + col / pool];
    o = std::min(o, d);
  }
};

// Calls fn(y) for each set bit of `row` (a volume row: bits along y).
template <typename Fn>
void ForEachBit(const uint64_t* row, size_t words, Fn fn) {
  for (size_t w = 0; w < words; ++w)
    for (uint64_t bits = row[w]; bits != 0; bits &= bits - 1)
      fn(uint32_t(w * 64 + size_t(std::countr_zero(bits))));
}

struct Layout {
  uint32_t scale = 1, pool = 1;
};

// The sizes of png_preview.h: scale up small volumes, pool large ones.
Layout LayoutFor(glm::uvec3 d) {
  const uint32_t longest = std::max({d.x, d.y, d.z});
  const uint64_t extent =
      std::max(uint64_t(d.x) + std::max(d.x, d.z), uint64_t(d.y) + std::max(d.y, d.z));
  const uint32_t room = kMaxSide - kGap;
  Layout layout;
  if (extent <= room) {
    layout.scale = std::clamp<uint32_t>((kMinPanel + longest - 1) / longest, 1, uint32_t(room / extent));
  } else {
    auto pooled = [](uint32_t n, uint32_t k) { return uint64_t((n + k - 1) / k); };
    uint32_t& pool = layout.pool;
    pool = uint32_t((extent + room - 1) / room);
    while (pooled(d.x, pool) + std::max(pooled(d.x, pool), pooled(d.z, pool)) > room ||
           pooled(d.y, pool) + std::max(pooled(d.y, pool), pooled(d.z, pool)) > room)
      ++pool;
  }
  return layout;
}

void Paint(const Panel& p, uint32_t scale, uint32_t left, uint32_t top, uint32_t image_width,
           std::vector<uint8_t>& rgb) {
  for (uint32_t row = 0; row < p.height * scale; ++row)
    for (uint32_t col = 0; col < p.width * scale; ++col) {
      const uint32_t depth = p.at(col / scale, row / scale);
      uint8_t* px = &rgb[(size_t(top + row) * image_width + left + col) * 3];
      if (depth == kNoHit) {
        std::memcpy(px, kPreviewEmptyRgb, 3);
      } else if (p.slice) {
        std::memcpy(px, kPreviewSliceRgb, 3);
      } else {
        // Nearest 100% bright, farthest 30%.
        const double t = p.depth_range > 1 ? double(depth) / (p.depth_range - 1) : 0.0;
        const double b = 1.0 - 0.7 * t;
        px[0] = uint8_t(255 * b + 0.5);
        px[1] = uint8_t(160 * b + 0.5);
        px[2] = uint8_t(50 * b + 0.5);
      }
    }
}

// Only POD state here: libpng's simplified API does its setjmp/longjmp internally and frees its
// structures itself on success and on error, so no C++ object is skipped by a longjmp.
Status EncodePng(AtomicFile& file, const std::string& path, uint32_t width, uint32_t height,
                 const uint8_t* rgb) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  image.width = width;
  image.height = height;
  image.format = PNG_FORMAT_RGB;
  if (png_image_write_to_stdio(&image, file.stream(), 0, rgb, png_int_32(width * 3), nullptr) == 0)
    return Internal("png " + path + ": libpng: " + image.message);
  return Status::Ok();
}

}  // namespace

struct PngPreviewStreamWriter::State {
  State(AtomicFile f, const std::string& p, glm::uvec3 d, Layout l)
      : file(std::move(f)), path(p), order("png " + p, d), layout(l),
        front(d.x, d.y, d.z, false, l.pool), side(d.z, d.y, d.x, false, l.pool),
        top(d.x, d.z, d.y, false, l.pool), slice(d.x, d.y, 1, true, l.pool),
        row_words((size_t(d.y) + 63) / 64), front_covered(row_words),
        side_covered(size_t(d.z) * row_words) {}
  AtomicFile file;
  std::string path;
  SlabOrder order;
  Layout layout;
  Panel front, side, top, slice;
  size_t row_words;
  // Rays already hit, so that each pixel takes its first hit only: along z in this slab
  // (front), along x in the slabs so far (side: one row of y bits per z).
  std::vector<uint64_t> front_covered, side_covered;
};

PngPreviewStreamWriter::PngPreviewStreamWriter(std::unique_ptr<State> state) : state_(std::move(state)) {}
PngPreviewStreamWriter::PngPreviewStreamWriter(PngPreviewStreamWriter&&) noexcept = default;
PngPreviewStreamWriter& PngPreviewStreamWriter::operator=(PngPreviewStreamWriter&&) noexcept = default;
PngPreviewStreamWriter::~PngPreviewStreamWriter() = default;

StatusOr<PngPreviewStreamWriter> PngPreviewStreamWriter::Create(const std::string& path,
                                                                const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableGrid("png", path, grid));
  ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::Create(path));
  return PngPreviewStreamWriter(
      std::make_unique<State>(std::move(file), path, grid.dims, LayoutFor(grid.dims)));
}

Status PngPreviewStreamWriter::AddSlab(const BitVolume& slab) {
  State& s = *state_;
  RETURN_IF_ERROR(s.order.Next(slab));
  const uint32_t x = s.order.next_x() - 1;
  const glm::uvec3 d = s.order.dims();
  std::fill(s.front_covered.begin(), s.front_covered.end(), 0);
  // Front wants the largest solid z first, so z runs down.
  for (uint32_t z = d.z; z-- > 0;) {
    const uint64_t* row = slab.Row(0, z);
    uint64_t* side_covered = &s.side_covered[size_t(z) * s.row_words];
    for (size_t w = 0; w < s.row_words; ++w) {
      const uint64_t front_fresh = row[w] & ~s.front_covered[w];
      s.front_covered[w] |= row[w];
      ForEachBit(&front_fresh, 1, [&](uint32_t b) {
        s.front.Hit(x, d.y - 1 - uint32_t(w * 64 + b), d.z - 1 - z);
      });
      // Slabs come in increasing x: a ray along x first hit here is hit nearest to -x.
      const uint64_t side_fresh = row[w] & ~side_covered[w];
      side_covered[w] |= row[w];
      ForEachBit(&side_fresh, 1, [&](uint32_t b) { s.side.Hit(z, d.y - 1 - uint32_t(w * 64 + b), x); });
    }
    for (size_t w = s.row_words; w-- > 0;)
      if (row[w] != 0) {
        const uint32_t y_max = uint32_t(w * 64 + 63 - size_t(std::countl_zero(row[w])));
        s.top.Hit(x, z, d.y - 1 - y_max);
        break;
      }
  }
  ForEachBit(slab.Row(0, d.z / 2), s.row_words, [&](uint32_t y) { s.slice.Hit(x, d.y - 1 - y, 0); });
  return Status::Ok();
}

Status PngPreviewStreamWriter::Finish() {
  State& s = *state_;
  RETURN_IF_ERROR(s.order.Done());
  const uint32_t scale = s.layout.scale;
  const uint32_t col0 = std::max(s.front.width, s.top.width) * scale;
  const uint32_t row0 = std::max(s.front.height, s.side.height) * scale;
  const uint32_t width = col0 + kGap + std::max(s.side.width, s.slice.width) * scale;
  const uint32_t height = row0 + kGap + std::max(s.top.height, s.slice.height) * scale;
  std::vector<uint8_t> rgb(size_t(width) * height * 3, 255);
  Paint(s.front, scale, 0, 0, width, rgb);
  Paint(s.side, scale, col0 + kGap, 0, width, rgb);
  Paint(s.top, scale, 0, row0 + kGap, width, rgb);
  Paint(s.slice, scale, col0 + kGap, row0 + kGap, width, rgb);
  RETURN_IF_ERROR(EncodePng(s.file, s.path, width, height, rgb.data()));
  return s.file.Commit();
}

Status WritePngPreview(const std::string& path, const BitVolume& volume, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableVolume("png", path, volume, grid));
  return WriteSlabs(volume, PngPreviewStreamWriter::Create(path, grid));
}

}  // namespace voxel::io
