// Bit-packed occupancy in binvox order: x slowest, then z, then y fastest.
// Storage is a row of 64-bit words per (x, z) pair, each row holding the ny bits along y,
// padded to whole words so that per-axis passes, votes and ORs work a word at a time.
// Padding bits are always zero (every writer keeps them so; Equal and Count rely on it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include <glm/vec3.hpp>

#include "common/huge_page_allocator.h"

namespace voxel {

class BitVolume {
 public:
  BitVolume() = default;
  explicit BitVolume(glm::uvec3 dims);

  const glm::uvec3& dims() const { return dims_; }
  size_t row_words() const { return row_words_; }
  size_t row_count() const { return size_t(dims_.x) * dims_.z; }
  uint64_t* Row(uint32_t x, uint32_t z) { return &words_[(size_t(x) * dims_.z + z) * row_words_]; }
  const uint64_t* Row(uint32_t x, uint32_t z) const {
    return &words_[(size_t(x) * dims_.z + z) * row_words_];
  }
  uint64_t* data() { return words_.data(); }
  const uint64_t* data() const { return words_.data(); }
  size_t word_count() const { return words_.size(); }
  // Mask of the valid bits in a row's last word.
  uint64_t LastWordMask() const;

  bool Get(uint32_t x, uint32_t y, uint32_t z) const {
    return (Row(x, z)[y >> 6] >> (y & 63)) & 1u;
  }
  void Set(uint32_t x, uint32_t y, uint32_t z, bool value = true) {
    uint64_t& w = Row(x, z)[y >> 6];
    const uint64_t bit = uint64_t(1) << (y & 63);
    w = value ? (w | bit) : (w & ~bit);
  }

  void Clear();
  void OrWith(const BitVolume& other);  // dims must match
  // ORs `part` in with its voxel (0,0,0) at `at`; part must fit: at + part.dims() <= dims().
  void OrAt(const BitVolume& part, glm::uvec3 at);
  // ORs `words` words of y bits (bit i = voxel y0 + i; bits past the row's end must be zero)
  // into row (x, z).
  void OrRowAt(uint32_t x, uint32_t z, uint32_t y0, const uint64_t* bits, size_t words);
  uint64_t Count() const;
  bool operator==(const BitVolume& other) const;
  bool operator!=(const BitVolume& other) const { return !(*this == other); }

  // The volume as one contiguous bit string in binvox order, 8 voxels per byte, first voxel in
  // the least significant bit, the last byte zero-padded (the wire checksum's layout).
  std::vector<uint8_t> PackBits() const;
  // Calls fn(value, length) for maximal runs of equal voxels in binvox order; covers every voxel.
  void ForEachRun(const std::function<void(bool, uint64_t)>& fn) const;

 private:
  glm::uvec3 dims_{0};
  size_t row_words_ = 0;
  std::vector<uint64_t, HugePageAllocator<uint64_t>> words_;
};

// Maximal runs of equal voxels over rows of y bits given one after another (binvox order when
// the rows come x slowest, then z): fn(value, length) is called as each run ends, and by
// Finish for the last one. Lets a writer take a volume a slab at a time.
class RunTracker {
 public:
  explicit RunTracker(std::function<void(bool, uint64_t)> fn) : fn_(std::move(fn)) {}
  // `bits` holds ny voxels in ceil(ny / 64) words.
  void AddRow(const uint64_t* bits, uint32_t ny);
  void Finish();

 private:
  std::function<void(bool, uint64_t)> fn_;
  bool current_ = false;
  uint64_t length_ = 0;
};

}  // namespace voxel
