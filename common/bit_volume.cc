#include "common/bit_volume.h"

#include <algorithm>
#include <bit>

namespace voxel {

BitVolume::BitVolume(glm::uvec3 dims)
    : dims_(dims), row_words_((size_t(dims.y) + 63) / 64),
      words_(size_t(dims.x) * dims.z * row_words_, 0) {}

void BitVolume::OrAt(const BitVolume& part, glm::uvec3 at) {
  const glm::uvec3 p = part.dims();
  for (uint32_t x = 0; x < p.x; ++x)
    for (uint32_t z = 0; z < p.z; ++z) OrRowAt(at.x + x, at.z + z, at.y, part.Row(x, z), part.row_words());
}

void BitVolume::OrRowAt(uint32_t x, uint32_t z, uint32_t y0, const uint64_t* bits, size_t words) {
  uint64_t* dst = Row(x, z) + (y0 >> 6);
  const unsigned shift = y0 & 63;
  if (shift == 0) {
    for (size_t w = 0; w < words; ++w) dst[w] |= bits[w];
    return;
  }
  const size_t room = row_words_ - (y0 >> 6);
  for (size_t w = 0; w < words; ++w) {
    dst[w] |= bits[w] << shift;
    if (w + 1 < room) dst[w + 1] |= bits[w] >> (64 - shift);
  }
}

uint64_t BitVolume::LastWordMask() const {
  const uint32_t tail = dims_.y & 63;
  return tail == 0 ? ~uint64_t(0) : (uint64_t(1) << tail) - 1;
}

void BitVolume::Clear() { std::fill(words_.begin(), words_.end(), 0); }

void BitVolume::OrWith(const BitVolume& other) {
  for (size_t i = 0; i < words_.size(); ++i) words_[i] |= other.words_[i];
}

namespace {

uint64_t CountPortable(const uint64_t* words, size_t n) {
  uint64_t count = 0;
  for (size_t i = 0; i < n; ++i) count += std::popcount(words[i]);
  return count;
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
// The baseline x86-64 target has no POPCNT instruction, so std::popcount is a library call
// there; every x86-64 CPU of the last 15 years has it, checked at run time.
__attribute__((target("popcnt"))) uint64_t CountWithPopcnt(const uint64_t* words, size_t n) {
  uint64_t count = 0;
  for (size_t i = 0; i < n; ++i) count += uint64_t(__builtin_popcountll(words[i]));
  return count;
}
#endif

}  // namespace

uint64_t BitVolume::Count() const {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool has_popcnt = __builtin_cpu_supports("popcnt");
  if (has_popcnt) return CountWithPopcnt(words_.data(), words_.size());
#endif
  return CountPortable(words_.data(), words_.size());
}

bool BitVolume::operator==(const BitVolume& other) const {
  return dims_ == other.dims_ && words_ == other.words_;
}

std::vector<uint8_t> BitVolume::PackBits() const {
  const uint64_t total = uint64_t(dims_.x) * dims_.y * dims_.z;
  std::vector<uint8_t> out((total + 7) / 8, 0);
  uint64_t pos = 0;
  for (size_t r = 0; r < row_count(); ++r) {
    const uint64_t* row = &words_[r * row_words_];
    for (uint32_t y = 0; y < dims_.y; ++y, ++pos)
      if ((row[y >> 6] >> (y & 63)) & 1u) out[pos >> 3] |= uint8_t(1u << (pos & 7));
  }
  return out;
}

void BitVolume::ForEachRun(const std::function<void(bool, uint64_t)>& fn) const {
  RunTracker runs(fn);
  for (size_t r = 0; r < row_count(); ++r) runs.AddRow(&words_[r * row_words_], dims_.y);
  runs.Finish();
}

void RunTracker::AddRow(const uint64_t* row, uint32_t ny) {
  uint32_t y = 0;
  while (y < ny) {
    const uint64_t word = row[y >> 6];
    const uint32_t in_word = std::min<uint32_t>(64 - (y & 63), ny - y);
    // Skip a whole stretch of equal bits inside this word at once.
    uint64_t bits = (word >> (y & 63));
    if (!current_) bits = ~bits;
    const uint32_t same = std::min<uint32_t>(std::countr_one(bits), in_word);
    if (same > 0) {
      length_ += same;
      y += same;
      continue;
    }
    if (length_ > 0) fn_(current_, length_);
    current_ = !current_;
    length_ = 0;
  }
}

void RunTracker::Finish() {
  if (length_ > 0) fn_(current_, length_);
  length_ = 0;
}

}  // namespace voxel
