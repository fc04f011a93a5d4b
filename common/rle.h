// The wire encoding of volumes: run lengths of x-slab ranges, and the volume checksum.
//
// Runs cover voxels in voxel order (x slowest, then z, then y fastest), alternate empty/solid
// and start with empty (a zero first run when the range starts solid). A run longer than 2^32-1
// is written as max, 0, rest. Decoders take hostile input: any run list that does not cover
// its slab range exactly, or an out-of-range slab range, is INVALID_ARGUMENT, never a crash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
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

// A slab, x, of a volume whose slabs are handed over one at a time: dims (1, ny, nz), valid
// during the call. An error stops the walk and is returned.
using SlabFn = std::function<Status(uint32_t x, const BitVolume& slab)>;

// DecodeRuns for a reader that does not hold the volume: the runs of slabs [x_begin, x_end) of a
// volume of `dims`, decoded one slab at a time into `fn`, in x order. The same checks, all made
// before the first slab is handed on, so a rejected message hands on nothing.
Status DecodeRunsBySlab(const uint32_t* runs, size_t count, uint32_t x_begin, uint32_t x_end,
                        glm::uvec3 dims, const SlabFn& fn);

// zlib's crc32 of PackBits(): 8 voxels per byte in voxel order, first voxel in the least
// significant bit, last byte zero-padded. Streams the bits; does not build the packed copy.
uint32_t VolumeCrc32(const BitVolume& volume);

namespace internal {
class CrcBitStream;
}

// VolumeCrc32 and the solid count of a volume that is handed over in pieces of whole x slabs,
// in x order (a stream that never holds the volume): after every slab of a volume, Finish()
// equals VolumeCrc32 of it.
class VolumeChecksum {
 public:
  VolumeChecksum();
  ~VolumeChecksum();
  VolumeChecksum(const VolumeChecksum&) = delete;
  VolumeChecksum& operator=(const VolumeChecksum&) = delete;

  // The next slabs: dims (k, ny, nz) with every call's ny and nz the same.
  void Add(const BitVolume& slabs);
  uint64_t solid_voxels() const { return solid_; }
  // The crc32 of everything added; call once, last.
  uint32_t Finish();

 private:
  std::unique_ptr<internal::CrcBitStream> stream_;
  uint64_t solid_ = 0;
};

}  // namespace voxel
