// The binvox file format (https://www.patrickmin.com/binvox/binvox.html): a text header, then
// run-length (value, count) byte pairs over the voxels in binvox order.
#pragma once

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

// Reads a binvox file back (header lines in any order). Any malformed or hostile input gives
// INVALID_ARGUMENT, never a crash or a huge allocation: the runs must cover exactly D^3 voxels.
StatusOr<std::pair<BitVolume, Grid>> ReadBinvox(const std::string& path);

}  // namespace voxel::io
