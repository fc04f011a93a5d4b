// The binvox file format (https://www.patrickmin.com/binvox/binvox.html): a text header, then
// run-length (value, count) byte pairs over the voxels in binvox order.
#pragma once

#include <memory>
#include <string>
#include <utility>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"

namespace voxel::io {

// Writes `volume` (dims must equal grid.dims and be a cube: binvox has one size for all axes)
// with translate = grid.origin and scale = D * voxel_size, so that voxel centers are
// translate + scale * (i + 0.5) / D as binvox readers expect. Written atomically (AtomicFile):
// a failed write leaves no file and keeps any old one.
// Errors: INVALID_ARGUMENT (non-cubic or mismatched dims, empty grid, unwritable path),
// NOT_FOUND (missing directory), INTERNAL (I/O error while writing).
Status WriteBinvox(const std::string& path, const BitVolume& volume, const Grid& grid);

// Writes a binvox file a slab at a time, without the volume: the grid's x slabs 0, 1, ... in
// order, each a BitVolume of dims (1, D, D), then Finish. The same bytes as WriteBinvox; the same
// atomic write (nothing is left if Finish is never called or fails). Errors as WriteBinvox's,
// and INVALID_ARGUMENT for a slab of other dims, one too many, or Finish before the last.
class BinvoxStreamWriter {
 public:
  static StatusOr<BinvoxStreamWriter> Create(const std::string& path, const Grid& grid);
  BinvoxStreamWriter(BinvoxStreamWriter&&) noexcept;
  BinvoxStreamWriter& operator=(BinvoxStreamWriter&&) noexcept;
  ~BinvoxStreamWriter();

  Status AddSlab(const BitVolume& slab);
  Status Finish();

 private:
  struct State;
  explicit BinvoxStreamWriter(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// Reads a binvox file back (header lines in any order). Any malformed or hostile input gives
// INVALID_ARGUMENT, never a crash or a huge allocation: the runs must cover exactly D^3 voxels.
StatusOr<std::pair<BitVolume, Grid>> ReadBinvox(const std::string& path);

}  // namespace voxel::io
