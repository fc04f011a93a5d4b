#include "io/vox_writer.h"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <glm/common.hpp>
#include <limits>
#include <string_view>
#include <vector>

#include "io/atomic_file.h"
#include "io/volume_formats.h"

namespace voxel::io {
namespace {

constexpr uint32_t kMaxModelSide = 256;  // XYZI coordinates are bytes
constexpr uint8_t kColorIndex = 1;

// One model: a box of the grid, in our axes.
struct Block {
  glm::uvec3 min;
  glm::uvec3 size;
};

// .vox integers are little-endian int32; the bytes are assembled explicitly so that the output
// does not depend on the host's byte order.
void Put32(std::string& out, int64_t value) {
  const uint32_t v = uint32_t(value);
  const char bytes[4] = {char(v), char(v >> 8), char(v >> 16), char(v >> 24)};
  out.append(bytes, 4);
}

void PutString(std::string& out, std::string_view s) {
  Put32(out, int64_t(s.size()));
  out.append(s);
}

std::string Chunk(std::string_view id, const std::string& content) {
  std::string out(id);
  Put32(out, int64_t(content.size()));
  Put32(out, 0);  // no children
  return out + content;
}

std::vector<Block> Blocks(glm::uvec3 dims) {
  std::vector<Block> blocks;
  for (uint32_t x = 0; x < dims.x; x += kMaxModelSide)
    for (uint32_t z = 0; z < dims.z; z += kMaxModelSide)
      for (uint32_t y = 0; y < dims.y; y += kMaxModelSide) {
        const glm::uvec3 min(x, y, z);
        blocks.push_back({min, glm::min(dims - min, glm::uvec3(kMaxModelSide))});
      }
  return blocks;
}

// Calls fn(x, z, w, bits) for each (x, z) row of the block and each word w of it, with `bits`
// masked to the block's y range.
template <typename Fn>
void ForEachBlockWord(const BitVolume& volume, const Block& b, Fn fn) {
  const uint32_t y0 = b.min.y, y1 = b.min.y + b.size.y;
  for (uint32_t x = b.min.x; x < b.min.x + b.size.x; ++x)
    for (uint32_t z = b.min.z; z < b.min.z + b.size.z; ++z) {
      const uint64_t* row = volume.Row(x, z);
      for (uint32_t w = y0 >> 6; w <= (y1 - 1) >> 6; ++w) {
        uint64_t bits = row[w];
        if (w == y0 >> 6) bits &= ~uint64_t(0) << (y0 & 63);
        if (w == (y1 - 1) >> 6 && (y1 & 63) != 0) bits &= (uint64_t(1) << (y1 & 63)) - 1;
        fn(x, z, w, bits);
      }
    }
}

// The XYZI entries of one block, in vox axes relative to the block. Counted first so that the
// buffer is sized once: a dense block holds 64 MiB of entries.
std::vector<uint8_t> BlockVoxels(const BitVolume& volume, const Block& b) {
  size_t count = 0;
  ForEachBlockWord(volume, b, [&](uint32_t, uint32_t, uint32_t, uint64_t bits) {
    count += size_t(std::popcount(bits));
  });
  std::vector<uint8_t> out(4 * count);
  uint8_t* entry = out.data();
  ForEachBlockWord(volume, b, [&](uint32_t x, uint32_t z, uint32_t w, uint64_t bits) {
    for (; bits != 0; bits &= bits - 1, entry += 4) {
      const uint32_t y = w * 64 + uint32_t(std::countr_zero(bits));
      entry[0] = uint8_t(x - b.min.x);
      entry[1] = uint8_t(z - b.min.z);
      entry[2] = uint8_t(y - b.min.y);
      entry[3] = kColorIndex;
    }
  });
  return out;
}

std::string SizeChunk(const Block& b) {
  std::string content;
  Put32(content, b.size.x);
  Put32(content, b.size.z);
  Put32(content, b.size.y);
  return Chunk("SIZE", content);
}

// nTRN, nGRP, nSHP and LAYR chunks for `blocks` (see the header for the ids).
std::string SceneGraph(const std::vector<Block>& blocks) {
  std::string out, c;
  auto transform = [&](int64_t id, int64_t child, int64_t layer, const std::string& t) {
    c.clear();
    Put32(c, id);
    Put32(c, 0);  // node attributes: none
    Put32(c, child);
    Put32(c, -1);  // reserved
    Put32(c, layer);
    Put32(c, 1);  // frames
    if (t.empty()) {
      Put32(c, 0);
    } else {
      Put32(c, 1);
      PutString(c, "_t");
      PutString(c, t);
    }
    out += Chunk("nTRN", c);
  };
  transform(0, 1, -1, "");
  c.clear();
  Put32(c, 1);
  Put32(c, 0);
  Put32(c, int64_t(blocks.size()));
  for (size_t m = 0; m < blocks.size(); ++m) Put32(c, int64_t(2 + 2 * m));
  out += Chunk("nGRP", c);
  for (size_t m = 0; m < blocks.size(); ++m) {
    // Vox axes (x, y, z) are ours (x, z, y); the anchor is the block's floor(size / 2) voxel.
    const glm::uvec3 center = blocks[m].min + blocks[m].size / 2u;
    transform(
        int64_t(2 + 2 * m), int64_t(3 + 2 * m), 0,
        std::to_string(center.x) + " " + std::to_string(center.z) + " " + std::to_string(center.y));
    std::string shape;
    Put32(shape, int64_t(3 + 2 * m));
    Put32(shape, 0);
    Put32(shape, 1);  // models
    Put32(shape, int64_t(m));
    Put32(shape, 0);  // model attributes
    out += Chunk("nSHP", shape);
  }
  c.clear();
  Put32(c, 0);
  Put32(c, 0);
  Put32(c, -1);
  out += Chunk("LAYR", c);
  return out;
}

std::string Palette() {
  // Entry i is colour index i + 1; only index 1 is used, a light grey that shades well.
  std::string content;
  for (int i = 0; i < 256; ++i) content.append("\xc8\xc8\xc8\xff", 4);
  return Chunk("RGBA", content);
}

}  // namespace

Status WriteVox(const std::string& path, const BitVolume& volume, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableVolume("vox", path, volume, grid));
  const std::vector<Block> blocks = Blocks(grid.dims);
  const std::string scene = SceneGraph(blocks);
  const std::string palette = Palette();
  // MAIN's children size is needed up front; every part but the voxels has a known size.
  constexpr uint64_t kModelOverhead = (12 + 12) + (12 + 4);  // SIZE chunk, XYZI chunk + count
  const uint64_t children =
      kModelOverhead * blocks.size() + 4 * volume.Count() + scene.size() + palette.size();
  if (children > uint64_t(std::numeric_limits<int32_t>::max()))
    return ResourceExhausted("vox " + path + ": " + std::to_string(volume.Count()) +
                             " solid voxels exceed the format's 2 GiB chunk size");

  ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::Create(path));
  std::string head = "VOX ";
  Put32(head, 150);
  head += "MAIN";
  Put32(head, 0);
  Put32(head, int64_t(children));
  file.Write(head);
  for (const Block& block : blocks) {
    file.Write(SizeChunk(block));
    const std::vector<uint8_t> voxels = BlockVoxels(volume, block);
    std::string xyzi = "XYZI";
    Put32(xyzi, int64_t(4 + voxels.size()));
    Put32(xyzi, 0);
    Put32(xyzi, int64_t(voxels.size() / 4));
    file.Write(xyzi);
    file.Write(voxels.data(), voxels.size());
  }
  file.Write(scene);
  file.Write(palette);
  return file.Commit();
}

}  // namespace voxel::io
