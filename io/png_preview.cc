#include "io/png_preview.h"

#include <png.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "io/atomic_file.h"
#include "io/volume_formats.h"

namespace voxel::io {
namespace {

constexpr uint32_t kGap = 2;
constexpr uint32_t kMaxSide = 2048;
constexpr uint32_t kMinPanel = 256;
constexpr uint32_t kNoHit = std::numeric_limits<uint32_t>::max();

// Depth of the first solid voxel along each ray (kNoHit if none), in image order: row 0 on top.
struct Panel {
  uint32_t width = 0, height = 0;
  uint32_t depth_range = 1;  // voxels along the ray, for shading
  bool slice = false;
  std::vector<uint32_t> depth;

  Panel(uint32_t w, uint32_t h, uint32_t range, bool is_slice)
      : width(w), height(h), depth_range(range), slice(is_slice), depth(size_t(w) * h, kNoHit) {}
  uint32_t& at(uint32_t col, uint32_t row) { return depth[size_t(row) * width + col]; }
  uint32_t at(uint32_t col, uint32_t row) const { return depth[size_t(row) * width + col]; }
};

// Calls fn(y) for each set bit of `row` (a volume row: bits along y).
template <typename Fn>
void ForEachBit(const uint64_t* row, size_t words, Fn fn) {
  for (size_t w = 0; w < words; ++w)
    for (uint64_t bits = row[w]; bits != 0; bits &= bits - 1)
      fn(uint32_t(w * 64 + size_t(std::countr_zero(bits))));
}

// The "covered" mask records rays already hit, so each pixel is written once however deep
// the volume is.
Panel Front(const BitVolume& v) {
  const glm::uvec3 d = v.dims();
  Panel p(d.x, d.y, d.z, false);
  std::vector<uint64_t> covered(v.row_words());
  for (uint32_t x = 0; x < d.x; ++x) {
    std::fill(covered.begin(), covered.end(), 0);
    for (uint32_t z = d.z; z-- > 0;) {
      const uint64_t* row = v.Row(x, z);
      for (size_t w = 0; w < covered.size(); ++w) {
        const uint64_t fresh = row[w] & ~covered[w];
        covered[w] |= row[w];
        ForEachBit(&fresh, 1,
                   [&](uint32_t b) { p.at(x, d.y - 1 - uint32_t(w * 64 + b)) = d.z - 1 - z; });
      }
    }
  }
  return p;
}

Panel Side(const BitVolume& v) {
  const glm::uvec3 d = v.dims();
  Panel p(d.z, d.y, d.x, false);
  std::vector<uint64_t> covered(v.row_words());
  for (uint32_t z = 0; z < d.z; ++z) {
    std::fill(covered.begin(), covered.end(), 0);
    for (uint32_t x = 0; x < d.x; ++x) {
      const uint64_t* row = v.Row(x, z);
      for (size_t w = 0; w < covered.size(); ++w) {
        const uint64_t fresh = row[w] & ~covered[w];
        covered[w] |= row[w];
        ForEachBit(&fresh, 1, [&](uint32_t b) { p.at(z, d.y - 1 - uint32_t(w * 64 + b)) = x; });
      }
    }
  }
  return p;
}

Panel Top(const BitVolume& v) {
  const glm::uvec3 d = v.dims();
  Panel p(d.x, d.z, d.y, false);
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z) {
      const uint64_t* row = v.Row(x, z);
      for (size_t w = v.row_words(); w-- > 0;)
        if (row[w] != 0) {
          const uint32_t y_max = uint32_t(w * 64 + 63 - size_t(std::countl_zero(row[w])));
          p.at(x, z) = d.y - 1 - y_max;
          break;
        }
    }
  return p;
}

Panel Slice(const BitVolume& v) {
  const glm::uvec3 d = v.dims();
  Panel p(d.x, d.y, 1, true);
  for (uint32_t x = 0; x < d.x; ++x)
    ForEachBit(v.Row(x, d.z / 2), v.row_words(), [&](uint32_t y) { p.at(x, d.y - 1 - y) = 0; });
  return p;
}

// Each output pixel keeps the nearest hit of its k x k block.
Panel Pool(const Panel& in, uint32_t k) {
  if (k == 1) return in;
  Panel out((in.width + k - 1) / k, (in.height + k - 1) / k, in.depth_range, in.slice);
  for (uint32_t row = 0; row < in.height; ++row)
    for (uint32_t col = 0; col < in.width; ++col) {
      uint32_t& o = out.at(col / k, row / k);
      o = std::min(o, in.at(col, row));
    }
  return out;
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

Status WritePngPreview(const std::string& path, const BitVolume& volume, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableVolume("png", path, volume, grid));
  const glm::uvec3 d = grid.dims;
  const uint32_t longest = std::max({d.x, d.y, d.z});
  const uint64_t extent =
      std::max(uint64_t(d.x) + std::max(d.x, d.z), uint64_t(d.y) + std::max(d.y, d.z));
  const uint32_t room = kMaxSide - kGap;
  uint32_t scale = 1, pool = 1;
  if (extent <= room) {
    scale = std::clamp<uint32_t>((kMinPanel + longest - 1) / longest, 1, uint32_t(room / extent));
  } else {
    auto pooled = [](uint32_t n, uint32_t k) { return uint64_t((n + k - 1) / k); };
    pool = uint32_t((extent + room - 1) / room);
    while (pooled(d.x, pool) + std::max(pooled(d.x, pool), pooled(d.z, pool)) > room ||
           pooled(d.y, pool) + std::max(pooled(d.y, pool), pooled(d.z, pool)) > room)
      ++pool;
  }
  const Panel front = Pool(Front(volume), pool), side = Pool(Side(volume), pool);
  const Panel top = Pool(Top(volume), pool), slice = Pool(Slice(volume), pool);
  const uint32_t col0 = std::max(front.width, top.width) * scale;
  const uint32_t row0 = std::max(front.height, side.height) * scale;
  const uint32_t width = col0 + kGap + std::max(side.width, slice.width) * scale;
  const uint32_t height = row0 + kGap + std::max(top.height, slice.height) * scale;
  std::vector<uint8_t> rgb(size_t(width) * height * 3, 255);
  Paint(front, scale, 0, 0, width, rgb);
  Paint(side, scale, col0 + kGap, 0, width, rgb);
  Paint(top, scale, 0, row0 + kGap, width, rgb);
  Paint(slice, scale, col0 + kGap, row0 + kGap, width, rgb);

  ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::Create(path));
  RETURN_IF_ERROR(EncodePng(file, path, width, height, rgb.data()));
  return file.Commit();
}

}  // namespace voxel::io
