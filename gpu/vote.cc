#include "gpu/vote.h"

#include <algorithm>
#include <vector>

namespace voxel::gpu {
namespace {

// Reuses the allocation when the dims match (clearing it), else allocates.
void ResetVolume(BitVolume* v, glm::uvec3 dims) {
  if (v->dims() == dims) {
    v->Clear();
  } else {
    *v = BitVolume(dims);
  }
}

}  // namespace

void ExpandColumnRow(const BitVolume& mask, int axis, uint32_t x, uint32_t z, size_t row_words,
                     uint64_t last_mask, uint64_t* out) {
  if (!mask.word_count()) {
    std::fill(out, out + row_words, 0);
    return;
  }
  if (axis == 1) {
    const bool bit = (mask.Row(x, 0)[z >> 6] >> (z & 63)) & 1u;
    std::fill(out, out + row_words, bit ? ~uint64_t(0) : 0);
    out[row_words - 1] &= last_mask;
    return;
  }
  const uint64_t* src = mask.Row(axis == 0 ? z : x, 0);
  std::copy(src, src + row_words, out);
}

void AxisVotes::Reset(glm::uvec3 grid_dims) {
  ResetVolume(&solid, grid_dims);
  leaked = false;
}

void AccumulateOpenPass(int axis, const BitVolume& exits, const BitVolume& entries,
                        const BitVolume& odd_exits, const BitVolume& odd_entries, AxisVotes* votes) {
  const glm::uvec3 d = exits.dims();
  const size_t rw = exits.row_words();
  const uint64_t last_mask = exits.LastWordMask();
  BitVolume odd = odd_exits;
  for (size_t i = 0; i < odd.word_count(); ++i) odd.data()[i] ^= odd_entries.data()[i];
  const bool leaks = odd.Count() > 0;
  if (leaks && !votes->leaked) {
    ResetVolume(&votes->leak, odd.dims());
    ResetVolume(&votes->full, d);
    ResetVolume(&votes->half, d);
    votes->leaked = true;
  }
  if (leaks) votes->leak.OrWith(odd);
  std::vector<uint64_t> leak_row(rw), te_row(rw), tn_row(rw);
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z) {
      const uint64_t* e = exits.Row(x, z);
      const uint64_t* n = entries.Row(x, z);
      uint64_t* solid = votes->solid.Row(x, z);
      if (!leaks) {
        for (size_t w = 0; w < rw; ++w) solid[w] |= e[w] ^ n[w];
        continue;
      }
      ExpandColumnRow(odd, axis, x, z, rw, last_mask, leak_row.data());
      ExpandColumnRow(odd_exits, axis, x, z, rw, last_mask, te_row.data());
      ExpandColumnRow(odd_entries, axis, x, z, rw, last_mask, tn_row.data());
      uint64_t* full = votes->full.Row(x, z);
      uint64_t* half = votes->half.Row(x, z);
      for (size_t w = 0; w < rw; ++w) {
        const uint64_t leak = leak_row[w];
        solid[w] |= (e[w] ^ n[w]) & ~leak;
        // Before the voxel: +1 if an entry, -1 if an exit; after it: +1 if an exit, -1 if an entry.
        const uint64_t e_after = te_row[w] ^ e[w], n_after = tn_row[w] ^ n[w];
        const uint64_t before_plus = n[w] & ~e[w], before_zero = ~(n[w] ^ e[w]);
        const uint64_t after_plus = e_after & ~n_after, after_zero = ~(e_after ^ n_after);
        full[w] |= before_plus & after_plus & leak;
        half[w] |= ((before_plus & after_zero) | (before_zero & after_plus)) & leak;
      }
      full[rw - 1] &= last_mask;
      half[rw - 1] &= last_mask;
    }
}

void VotePlain(const std::array<AxisVotes, 3>& axes, BitVolume* out) {
  const uint64_t* a = axes[0].solid.data();
  const uint64_t* b = axes[1].solid.data();
  const uint64_t* c = axes[2].solid.data();
  uint64_t* o = out->data();
  for (size_t i = 0; i < out->word_count(); ++i) o[i] = Majority(a[i], b[i], c[i]);
}

void VoteLeakAware(const std::array<AxisVotes, 3>& axes, BitVolume* out) {
  const bool any_leak = axes[0].leaked || axes[1].leaked || axes[2].leaked;
  if (!any_leak) {
    VotePlain(axes, out);
    return;
  }
  const glm::uvec3 d = out->dims();
  const size_t rw = out->row_words();
  const uint64_t last_mask = out->LastWordMask();
  std::vector<uint64_t> leak[3];
  for (auto& l : leak) l.resize(rw);
  const std::vector<uint64_t> zeros(rw, 0);
  for (uint32_t x = 0; x < d.x; ++x)
    for (uint32_t z = 0; z < d.z; ++z) {
      const uint64_t* s[3];
      const uint64_t* full[3];
      const uint64_t* half[3];
      for (int axis = 0; axis < 3; ++axis) {
        const bool has = axes[axis].leaked;
        if (has) {
          ExpandColumnRow(axes[axis].leak, axis, x, z, rw, last_mask, leak[axis].data());
        } else {
          std::fill(leak[axis].begin(), leak[axis].end(), 0);
        }
        s[axis] = axes[axis].solid.Row(x, z);
        full[axis] = has ? axes[axis].full.Row(x, z) : zeros.data();
        half[axis] = has ? axes[axis].half.Row(x, z) : zeros.data();
      }
      uint64_t* o = out->Row(x, z);
      for (size_t w = 0; w < rw; ++w) {
        const uint64_t sw[3] = {s[0][w], s[1][w], s[2][w]};
        const uint64_t lw[3] = {leak[0][w], leak[1][w], leak[2][w]};
        const uint64_t fw[3] = {full[0][w], full[1][w], full[2][w]};
        const uint64_t hw[3] = {half[0][w], half[1][w], half[2][w]};
        o[w] = LeakAwareVoteWord(sw, lw, fw, hw);
      }
      o[rw - 1] &= last_mask;
    }
}

}  // namespace voxel::gpu
