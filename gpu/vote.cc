#include "gpu/vote.h"

#include <vector>

namespace voxel::gpu {
namespace {

const BitVolume& RawOf(const AxisVotes& a) { return a.raw.word_count() ? a.raw : a.solid; }

// Leak bits over y for row (x, z) of axis `axis`, expanded into `out` (row_words words).
void LeakRow(const AxisVotes& a, int axis, uint32_t x, uint32_t z, size_t row_words,
             uint64_t last_mask, uint64_t* out) {
  if (!a.leak.word_count()) {
    std::fill(out, out + row_words, 0);
    return;
  }
  if (axis == 1) {
    const bool bit = (a.leak.Row(x, 0)[z >> 6] >> (z & 63)) & 1u;
    std::fill(out, out + row_words, bit ? ~uint64_t(0) : 0);
    out[row_words - 1] &= last_mask;
    return;
  }
  const uint64_t* src = a.leak.Row(axis == 0 ? z : x, 0);
  std::copy(src, src + row_words, out);
}

}  // namespace

void VotePlain(const std::array<AxisVotes, 3>& axes, BitVolume* out) {
  const uint64_t* a = RawOf(axes[0]).data();
  const uint64_t* b = RawOf(axes[1]).data();
  const uint64_t* c = RawOf(axes[2]).data();
  uint64_t* o = out->data();
  for (size_t i = 0; i < out->word_count(); ++i) o[i] = (a[i] & b[i]) | (a[i] & c[i]) | (b[i] & c[i]);
}

void VoteLeakAware(const std::array<AxisVotes, 3>& axes, BitVolume* out) {
  const glm::uvec3 d = out->dims();
  const size_t rw = out->row_words();
  const uint64_t last_mask = out->LastWordMask();
  std::vector<uint64_t> leak[3];
  for (auto& l : leak) l.resize(rw);
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z) {
      for (int axis = 0; axis < 3; ++axis)
        LeakRow(axes[axis], axis, x, z, rw, last_mask, leak[axis].data());
      const uint64_t* s[3] = {axes[0].solid.Row(x, z), axes[1].solid.Row(x, z), axes[2].solid.Row(x, z)};
      const uint64_t* r[3] = {RawOf(axes[0]).Row(x, z), RawOf(axes[1]).Row(x, z), RawOf(axes[2]).Row(x, z)};
      uint64_t* o = out->Row(x, z);
      for (size_t w = 0; w < rw; ++w) {
        const uint64_t a = s[0][w], b = s[1][w], c = s[2][w];
        const uint64_t ka = a | ~leak[0][w], kb = b | ~leak[1][w], kc = c | ~leak[2][w];
        const uint64_t two = (a & b) | (a & c) | (b & c);
        const uint64_t any = a | b | c;
        const uint64_t all_known = ka & kb & kc;
        const uint64_t none_known = ~(ka | kb | kc);
        const uint64_t plain = (r[0][w] & r[1][w]) | (r[0][w] & r[2][w]) | (r[1][w] & r[2][w]);
        o[w] = (two | (any & ~all_known) | (none_known & plain));
      }
      o[rw - 1] &= last_mask;
    }
}

}  // namespace voxel::gpu
