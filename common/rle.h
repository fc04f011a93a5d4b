// The wire encoding of volumes: run lengths of x-slab ranges, and the volume checksum.
//
// Runs cover voxels in voxel order (x slowest, then z, then y fastest), alternate empty/solid
// and start with empty (a zero first run when the range starts solid). A run longer than 2^32-1
// is written as max, 0, rest. Decoders take hostile input: any run list that does not cover
// its slab range exactly, or an out-of-range slab range, is INVALID_ARGUMENT, never a crash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/bit_volume.h"
#include "common/status.h"

namespace voxel {

// Runs of slabs x in [x_begin, x_end) (x_begin < x_end <= nx).
std::vector<uint32_t> EncodeRuns(const BitVolume& volume, uint32_t x_begin, uint32_t x_end);

// Writes the decoded slabs [x_begin, x_end) into *volume (whose dims give the layout); other
// slabs are untouched.
Status DecodeRuns(const uint32_t* runs, size_t count, uint32_t x_begin, uint32_t x_end,
                  BitVolume* volume);

// zlib's crc32 of PackBits(): 8 voxels per byte in voxel order, first voxel in the least
// significant bit, last byte zero-padded. Streams the bits; does not build the packed copy.
uint32_t VolumeCrc32(const BitVolume& volume);

}  // namespace voxel
