#include "common/rle.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cassert>
#include <limits>
#include <string>

#include <isa-l/crc.h>

#include "common/rle_internal.h"

namespace voxel {
namespace internal {

uint32_t* WriteRun(uint64_t length, uint32_t* out) {
  const uint64_t pairs = length > kMaxRun ? (length - 1) / kMaxRun : 0;
  for (uint64_t k = 0; k < pairs; ++k) {
    *out++ = uint32_t(kMaxRun);
    *out++ = 0;
  }
  *out++ = uint32_t(length - pairs * kMaxRun);
  return out;
}

}  // namespace internal

namespace {

constexpr uint64_t kAllOnes = ~uint64_t(0);

// Sets bits [a, b) of a word array (a < b); the words start cleared, so OR is enough.
inline void SetBits(uint64_t* words, uint64_t a, uint64_t b) {
  const uint64_t wa = a >> 6, wb = b >> 6;
  const unsigned ba = unsigned(a & 63), bb = unsigned(b & 63);
  if (wa == wb) {
    words[wa] |= ((uint64_t(1) << (bb - ba)) - 1) << ba;
    return;
  }
  words[wa] |= kAllOnes << ba;
  std::fill(words + wa + 1, words + wb, kAllOnes);
  if (bb != 0) words[wb] |= (uint64_t(1) << bb) - 1;
}

std::string RangeName(uint32_t x_begin, uint32_t x_end) {
  return "slabs [" + std::to_string(x_begin) + ", " + std::to_string(x_end) + ")";
}

inline uint64_t ToLittleEndian(uint64_t w) {
  if constexpr (std::endian::native == std::endian::little) {
    return w;
  } else {
    return __builtin_bswap64(w);
  }
}

// zlib's crc32 (the wire's checksum), computed by ISA-L: the same values, chained the same way
// (checked against zlib by rle_test), several times as fast with carry-less multiplies
// (docs/benchmarks.md, bench/checksum_bench). A 4096^3 job checksums 8 GiB, on the server and
// again on the client.
uint32_t Crc32(uint32_t crc, const void* bytes, size_t n) {
  return crc32_gzip_refl(crc, static_cast<const unsigned char*>(bytes), n);
}

}  // namespace

namespace internal {

// Feeds bit strings of any length into the crc32 as packed little-endian bytes. Rows whose
// length is not a multiple of 64 land at arbitrary bit offsets, so bits gather in `acc_` and
// leave a whole word at a time through a buffer big enough to amortize the crc32 calls.
class CrcBitStream {
 public:
  // `bits` holds n valid bits (1..64) in its low end; the bits above them are zero.
  void Push(uint64_t bits, unsigned n) {
    acc_ |= bits << fill_;
    fill_ += n;
    if (fill_ >= 64) {
      PutWord(acc_);
      fill_ -= 64;
      // The bits of `bits` that did not fit; a shift by 64 would be undefined, hence the test.
      acc_ = fill_ == 0 ? 0 : bits >> (n - fill_);
    }
  }

  // n whole words; while the stream is word-aligned (rows of whole words keep it so) they go to
  // the crc as they lie, without passing through the buffer.
  void PushWords(const uint64_t* words, size_t n) {
    if (fill_ != 0 || std::endian::native != std::endian::little) {
      for (size_t i = 0; i < n; ++i) Push(words[i], 64);
      return;
    }
    Flush();
    crc_ = Crc32(crc_, words, n * sizeof(uint64_t));
  }

  // The last partial word goes out as only the bytes it touches (the zero-padded last byte).
  uint32_t Finish() {
    const uint64_t le = ToLittleEndian(acc_);
    const size_t tail_bytes = (fill_ + 7) / 8;
    Flush();
    crc_ = Crc32(crc_, &le, tail_bytes);
    acc_ = 0;
    fill_ = 0;
    return crc_;
  }

 private:
  void PutWord(uint64_t w) {
    buffer_[used_++] = ToLittleEndian(w);
    if (used_ == buffer_.size()) Flush();
  }
  void Flush() {
    crc_ = Crc32(crc_, buffer_.data(), used_ * sizeof(uint64_t));
    used_ = 0;
  }

  uint32_t crc_ = 0;  // the crc32 of nothing
  std::array<uint64_t, 4096> buffer_;
  size_t used_ = 0;
  uint64_t acc_ = 0;
  unsigned fill_ = 0;
};

}  // namespace internal

namespace {

using internal::CrcBitStream;

// One walk over the runs of slabs [x_begin, x_end): counts them, or writes them at `out`.
// EncodeRuns walks twice so that the list is allocated once at its exact size: one more read of
// the slabs is cheaper than growing the list by copies, which dominates on noisy volumes (a run
// every few voxels, four bytes each).
template <bool kCountOnly>
size_t WalkRuns(const BitVolume& volume, uint32_t x_begin, uint32_t x_end, uint32_t* out) {
  const glm::uvec3 d = volume.dims();
  const size_t row_words = volume.row_words();
  const size_t rows = size_t(x_end - x_begin) * d.z;
  const unsigned tail_bits = unsigned(d.y - (row_words - 1) * 64);  // 1..64
  const uint64_t tail_mask = tail_bits == 64 ? kAllOnes : (uint64_t(1) << tail_bits) - 1;
  const uint64_t* word = volume.Row(x_begin, 0);
  uint32_t* const out_begin = out;
  size_t count = 0;
  uint64_t base = 0;       // voxel index (within the range) of the current word's bit 0
  uint64_t run_start = 0;  // voxel index where the current run began
  uint64_t previous = 0;   // the voxel before the current word: 0 at first, runs start empty
  // Only a run that grew across words can pass what 32 bits hold.
  const auto put_long = [&](uint64_t length) {
    if constexpr (kCountOnly) {
      count += size_t(internal::RunEntries(length));
    } else if (length <= internal::kMaxRun) [[likely]] {
      *out++ = uint32_t(length);
    } else {
      out = internal::WriteRun(length, out);
    }
  };
  for (size_t r = 0; r < rows; ++r) {
    for (size_t i = 0; i < row_words; ++i, ++word) {
      const bool last = i + 1 == row_words;
      const unsigned n = last ? tail_bits : 64;
      const uint64_t w = *word;
      // Bit p is set where voxel p differs from the one before it: each one ends a run. Walking
      // the set bits costs one iteration per run and no unpredictable branch inside a run.
      uint64_t ends = (w ^ ((w << 1) | previous)) & (last ? tail_mask : kAllOnes);
      previous = (w >> (n - 1)) & 1;
      if (ends != 0) {
        uint64_t at = uint64_t(std::countr_zero(ends));
        ends &= ends - 1;
        put_long(base + at - run_start);
        if constexpr (kCountOnly) {
          count += size_t(std::popcount(ends));
          at = 63 - uint64_t(std::countl_zero(ends | (uint64_t(1) << at)));
        } else {
          while (ends != 0) {
            const uint64_t next = uint64_t(std::countr_zero(ends));
            ends &= ends - 1;
            *out++ = uint32_t(next - at);
            at = next;
          }
        }
        run_start = base + at;
      }
      base += n;
    }
  }
  put_long(base - run_start);  // > 0: the last run holds at least the last voxel
  return kCountOnly ? count : size_t(out - out_begin);
}

}  // namespace

std::vector<uint32_t> EncodeRuns(const BitVolume& volume, uint32_t x_begin, uint32_t x_end) {
  const glm::uvec3 d = volume.dims();
  assert(x_begin < x_end && x_end <= d.x);
  x_end = std::min(x_end, d.x);
  if (x_begin >= x_end || d.y == 0 || d.z == 0) return {};
  std::vector<uint32_t> runs(WalkRuns<true>(volume, x_begin, x_end, nullptr));
  [[maybe_unused]] const size_t written = WalkRuns<false>(volume, x_begin, x_end, runs.data());
  assert(written == runs.size());
  return runs;
}

namespace {

// The checks every decoder makes before writing anything: a non-empty slab range of `d`, and
// runs that cover exactly its voxels. Comparing against what is left (not summing first) means
// no sum can overflow.
Status CheckRuns(const uint32_t* runs, size_t count, uint32_t x_begin, uint32_t x_end,
                 glm::uvec3 d) {
  if (x_begin >= x_end || x_end > d.x) {
    return InvalidArgument("runs: " + RangeName(x_begin, x_end) + " is not a non-empty range of " +
                           std::to_string(d.x) + " slabs");
  }
  if (d.y == 0 || d.z == 0) return InvalidArgument("runs: the volume has no voxels");
  if (count == 0 || runs == nullptr) {
    return InvalidArgument("runs: empty run list for " + RangeName(x_begin, x_end));
  }
  const uint64_t total = uint64_t(x_end - x_begin) * d.z * d.y;
  uint64_t covered = 0;
  for (size_t i = 0; i < count; ++i) {
    if (runs[i] > total - covered) {
      return InvalidArgument("runs: more than the " + std::to_string(total) + " voxels of " +
                             RangeName(x_begin, x_end) + " (run " + std::to_string(i) + ")");
    }
    covered += runs[i];
  }
  if (covered != total) {
    return InvalidArgument("runs: " + std::to_string(covered) + " of the " +
                           std::to_string(total) + " voxels of " + RangeName(x_begin, x_end));
  }
  return Status::Ok();
}

}  // namespace

Status DecodeRuns(const uint32_t* runs, size_t count, uint32_t x_begin, uint32_t x_end,
                  BitVolume* volume) {
  if (volume == nullptr) return InvalidArgument("DecodeRuns: no volume to decode into");
  const glm::uvec3 d = volume->dims();
  // Everything is checked before writing, so that a rejected message leaves the volume as it was.
  RETURN_IF_ERROR(CheckRuns(runs, count, x_begin, x_end, d));
  const uint64_t total = uint64_t(x_end - x_begin) * d.z * d.y;
  uint64_t* base = volume->Row(x_begin, 0);
  const size_t row_words = volume->row_words();
  const size_t rows = size_t(x_end - x_begin) * d.z;
  std::fill(base, base + rows * row_words, 0);
  // Rows of whole words have no padding: the range is then one bit string, one row long.
  const uint64_t row_bits = d.y % 64 == 0 ? total : d.y;
  const size_t row_stride = d.y % 64 == 0 ? 0 : row_words;
  size_t row = 0;
  uint64_t y = 0;  // position inside `row`
  bool solid = false;
  for (size_t i = 0; i < count; ++i, solid = !solid) {
    uint64_t length = runs[i];
    if (!solid) {
      y += length;
      if (y >= row_bits) {
        row += y / row_bits;
        y %= row_bits;
      }
      continue;
    }
    while (length > 0) {
      const uint64_t n = std::min(length, row_bits - y);
      SetBits(base + row * row_stride, y, y + n);
      y += n;
      length -= n;
      if (y == row_bits) {
        y = 0;
        ++row;
      }
    }
  }
  return Status::Ok();
}

Status DecodeRunsBySlab(const uint32_t* runs, size_t count, uint32_t x_begin, uint32_t x_end,
                        glm::uvec3 dims, const SlabFn& fn) {
  RETURN_IF_ERROR(CheckRuns(runs, count, x_begin, x_end, dims));
  const uint64_t slab_voxels = uint64_t(dims.y) * dims.z;
  BitVolume slab(glm::uvec3(1, dims.y, dims.z));
  // The message's runs, cut at slab ends into each slab's own run list (starting empty).
  std::vector<uint32_t> slab_runs;
  uint64_t left = slab_voxels;  // of slab x, not yet covered
  uint32_t x = x_begin;
  bool solid = false;
  for (size_t i = 0; i < count; ++i, solid = !solid) {
    uint64_t length = runs[i];
    do {
      if (x == x_end) break;  // only empty runs are left (CheckRuns counted the voxels)
      const uint64_t n = std::min(length, left);
      if ((slab_runs.size() % 2 == 1) != solid) slab_runs.push_back(0);
      slab_runs.push_back(uint32_t(n));
      left -= n;
      length -= n;
      if (left == 0) {
        RETURN_IF_ERROR(DecodeRuns(slab_runs.data(), slab_runs.size(), 0, 1, &slab));
        RETURN_IF_ERROR(fn(x, slab));
        ++x;
        slab_runs.clear();
        left = slab_voxels;
      }
    } while (length > 0);
  }
  return Status::Ok();
}

uint32_t VolumeCrc32(const BitVolume& volume) {
  const glm::uvec3 d = volume.dims();
  if (d.y % 64 == 0 && std::endian::native == std::endian::little) {
    // Whole-word rows: the storage already is the packed bit string.
    return Crc32(0, volume.data(), volume.word_count() * sizeof(uint64_t));
  }
  VolumeChecksum checksum;
  checksum.Add(volume);
  return checksum.Finish();
}

VolumeChecksum::VolumeChecksum() : stream_(std::make_unique<CrcBitStream>()) {}
VolumeChecksum::~VolumeChecksum() = default;

void VolumeChecksum::Add(const BitVolume& slabs) {
  solid_ += slabs.Count();
  const size_t row_words = slabs.row_words();
  if (row_words == 0) return;
  const unsigned tail_bits = unsigned(slabs.dims().y - (row_words - 1) * 64);
  if (tail_bits == 64) {
    stream_->PushWords(slabs.data(), slabs.word_count());
    return;
  }
  const uint64_t* word = slabs.data();
  for (size_t r = 0; r < slabs.row_count(); ++r) {
    for (size_t i = 0; i + 1 < row_words; ++i) stream_->Push(*word++, 64);
    stream_->Push(*word++, tail_bits);
  }
}

uint32_t VolumeChecksum::Finish() { return stream_->Finish(); }

}  // namespace voxel
