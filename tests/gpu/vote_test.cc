// The votes against a scalar reference written from gpu/vote.h's contract: every combination of
// per-axis solid, leak and winding estimate, and AccumulateOpenPass's estimate per column.
#include "gpu/vote.h"

#include <array>
#include <cstdint>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "common/grid.h"
#include "gpu/slice_backend.h"

namespace voxel::gpu {
namespace {

// Dims whose rows end mid-word, so the padding bits are exercised too.
constexpr glm::uvec3 kDims(41, 70, 37);

Grid TestGrid() {
  Grid grid;
  grid.dims = kDims;
  grid.voxel_size = 1.0;
  return grid;
}

// Whether the column of `axis` through voxel (x, y, z) is set in a MakeColumnMask mask.
bool ColumnBit(const BitVolume& mask, int axis, uint32_t x, uint32_t y, uint32_t z) {
  if (axis == 0) return mask.Get(z, y, 0);
  if (axis == 1) return mask.Get(x, z, 0);
  return mask.Get(x, y, 0);
}

void SetColumnBit(BitVolume* mask, int axis, uint32_t x, uint32_t y, uint32_t z) {
  if (axis == 0) mask->Set(z, y, 0);
  else if (axis == 1) mask->Set(x, z, 0);
  else mask->Set(x, y, 0);
}

BitVolume RandomVolume(glm::uvec3 dims, std::mt19937& rng, int percent) {
  BitVolume v(dims);
  std::uniform_int_distribution<int> roll(0, 99);
  for (uint32_t x = 0; x < dims.x; ++x)
    for (uint32_t z = 0; z < dims.z; ++z)
      for (uint32_t y = 0; y < dims.y; ++y)
        if (roll(rng) < percent) v.Set(x, y, z);
  return v;
}

// The leak-aware vote at one voxel, as vote.h states it.
bool ReferenceLeakAware(const std::array<bool, 3>& solid, const std::array<bool, 3>& leak,
                        const std::array<bool, 3>& full, const std::array<bool, 3>& half) {
  int known = 0, known_solid = 0;
  double sum = 0.0;  // the mean's numerator, with known axes as 0 or 1 and unknown ones estimated
  for (int a = 0; a < 3; ++a) {
    const bool is_known = solid[a] || !leak[a];
    if (is_known) {
      ++known;
      known_solid += solid[a];
      sum += solid[a];
    } else {
      sum += full[a] ? 1.0 : half[a] ? 0.5 : 0.0;
    }
  }
  if (known >= 2) return 2 * known_solid >= known;
  return sum / 3.0 >= 0.5;
}

TEST(VoteTest, LeakAwareMatchesTheScalarRuleForEveryCombination) {
  std::mt19937 rng(11);
  std::array<AxisVotes, 3> axes;
  const Grid grid = TestGrid();
  for (int a = 0; a < 3; ++a) {
    axes[a].Reset(kDims);
    axes[a].solid = RandomVolume(kDims, rng, 50);
    axes[a].full = RandomVolume(kDims, rng, 50);
    axes[a].half = RandomVolume(kDims, rng, 50);
    axes[a].leak = MakeColumnMask(a, grid);
    const glm::uvec3 mask_dims = axes[a].leak.dims();
    axes[a].leak = RandomVolume(mask_dims, rng, 50);
    axes[a].leaked = true;
  }
  BitVolume out(kDims);
  VoteLeakAware(axes, &out);

  std::set<int> combinations;
  uint64_t mismatches = 0;
  for (uint32_t x = 0; x < kDims.x; ++x)
    for (uint32_t y = 0; y < kDims.y; ++y)
      for (uint32_t z = 0; z < kDims.z; ++z) {
        std::array<bool, 3> s, l, f, h;
        int combination = 0;
        for (int a = 0; a < 3; ++a) {
          s[a] = axes[a].solid.Get(x, y, z);
          l[a] = ColumnBit(axes[a].leak, a, x, y, z);
          f[a] = axes[a].full.Get(x, y, z);
          h[a] = axes[a].half.Get(x, y, z);
          combination = combination * 16 + s[a] * 8 + l[a] * 4 + f[a] * 2 + h[a];
        }
        combinations.insert(combination);
        if (out.Get(x, y, z) != ReferenceLeakAware(s, l, f, h) && ++mismatches <= 5)
          ADD_FAILURE() << "voxel " << x << "," << y << "," << z << " combination " << combination;
      }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_EQ(combinations.size(), 4096u) << "the random volumes must cover every combination";
}

TEST(VoteTest, WithoutLeaksLeakAwareIsThePlainMajority) {
  std::mt19937 rng(5);
  std::array<AxisVotes, 3> axes;
  for (int a = 0; a < 3; ++a) {
    axes[a].Reset(kDims);
    axes[a].solid = RandomVolume(kDims, rng, 50);
  }
  BitVolume plain(kDims), leak_aware(kDims);
  VotePlain(axes, &plain);
  VoteLeakAware(axes, &leak_aware);
  EXPECT_EQ(plain, leak_aware);
  for (uint32_t x = 0; x < kDims.x; ++x)
    for (uint32_t y = 0; y < kDims.y; ++y)
      for (uint32_t z = 0; z < kDims.z; ++z) {
        const int votes = axes[0].solid.Get(x, y, z) + axes[1].solid.Get(x, y, z) +
                          axes[2].solid.Get(x, y, z);
        ASSERT_EQ(plain.Get(x, y, z), votes >= 2) << x << "," << y << "," << z;
      }
}

// One open group's pass, from its crossings: per column a list of crossings (depth, exit or
// entry), turned into the exits/entries parity volumes a backend draws, and the expected votes
// computed from the counts directly.
TEST(VoteTest, AccumulateOpenPassEstimatesTheWindingNumberPerColumn) {
  const Grid grid = TestGrid();
  std::mt19937 rng(3);
  for (int axis = 0; axis < 3; ++axis) {
    const int u_axis = (axis + 1) % 3, v_axis = (axis + 2) % 3;
    const uint32_t depth = kDims[axis];
    BitVolume exits(kDims), entries(kDims);
    BitVolume odd_exits = MakeColumnMask(axis, grid), odd_entries = MakeColumnMask(axis, grid);
    // Expected per voxel: solid (even total), leak column, estimate full / half.
    BitVolume want_solid(kDims), want_full(kDims), want_half(kDims);
    BitVolume want_leak = MakeColumnMask(axis, grid);
    std::uniform_int_distribution<uint32_t> count(0, 3), at(0, depth), kind(0, 1);
    for (uint32_t u = 0; u < kDims[u_axis]; ++u)
      for (uint32_t v = 0; v < kDims[v_axis]; ++v) {
        // Crossings before voxel k toggle voxels k..; each is an exit or an entry.
        std::vector<std::pair<uint32_t, bool>> crossings(count(rng));  // (first voxel, exit?)
        for (auto& c : crossings) c = {at(rng), kind(rng) == 1};
        int total_exits = 0, total_entries = 0;
        for (const auto& c : crossings) (c.second ? total_exits : total_entries) += 1;
        const bool odd = (total_exits + total_entries) % 2 == 1;
        for (uint32_t k = 0; k < depth; ++k) {
          glm::uvec3 p;
          p[axis] = k;
          p[u_axis] = u;
          p[v_axis] = v;
          int exits_before = 0, entries_before = 0;
          for (const auto& c : crossings)
            if (c.first <= k) (c.second ? exits_before : entries_before) += 1;
          if (exits_before % 2) exits.Set(p.x, p.y, p.z);
          if (entries_before % 2) entries.Set(p.x, p.y, p.z);
          const bool parity = (exits_before + entries_before) % 2 == 1;
          if (!odd) {
            if (parity) want_solid.Set(p.x, p.y, p.z);
            continue;
          }
          if (k == 0) SetColumnBit(&want_leak, axis, p.x, p.y, p.z);
          // Parities taken as counts, as the contract says (exact for one or two crossings).
          const int e_before = exits_before % 2, n_before = entries_before % 2;
          const int e_after = (total_exits - exits_before) % 2, n_after = (total_entries - entries_before) % 2;
          const int twice_w = (n_before - e_before) + (e_after - n_after);
          if (twice_w >= 2) want_full.Set(p.x, p.y, p.z);
          if (twice_w == 1) want_half.Set(p.x, p.y, p.z);
        }
        glm::uvec3 p0;
        p0[axis] = 0;
        p0[u_axis] = u;
        p0[v_axis] = v;
        if (total_exits % 2) SetColumnBit(&odd_exits, axis, p0.x, p0.y, p0.z);
        if (total_entries % 2) SetColumnBit(&odd_entries, axis, p0.x, p0.y, p0.z);
      }
    AxisVotes votes;
    votes.Reset(kDims);
    AccumulateOpenPass(axis, exits, entries, odd_exits, odd_entries, &votes);
    ASSERT_TRUE(votes.leaked) << "axis " << axis << ": the random columns include odd ones";
    EXPECT_EQ(votes.solid, want_solid) << "axis " << axis;
    EXPECT_EQ(votes.leak, want_leak) << "axis " << axis;
    EXPECT_EQ(votes.full, want_full) << "axis " << axis;
    EXPECT_EQ(votes.half, want_half) << "axis " << axis;
  }
}

}  // namespace
}  // namespace voxel::gpu
