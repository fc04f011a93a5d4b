// NumPy outputs, loaded with np.load and nothing else: .npy (the volume) and .npz (the volume
// with its placement in world space, compressed).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "io/volume_stream_writer.h"

namespace voxel::io {

// Writes an .npy file (format version 1.0): dtype uint8 ('|u1'), 0 = empty and 1 = solid,
// shape (nx, ny, nz), C order, so that array[x, y, z] is voxel (x, y, z) and z varies fastest.
// Written atomically, one x slab of ny * nz bytes in memory at a time. Errors: those of
// CheckWritableVolume (volume_formats.h) and AtomicFile, naming the path.
Status WriteNpy(const std::string& path, const BitVolume& volume, const Grid& grid);

// The same file a slab at a time (the data is in slab order already), holding one slab's bytes:
// the contract of VolumeStreamWriter (volume_stream_writer.h). Create's errors: those of
// CheckWritableGrid and AtomicFile.
class NpyStreamWriter {
 public:
  static StatusOr<NpyStreamWriter> Create(const std::string& path, const Grid& grid);
  Status AddSlab(const BitVolume& slab) { return samples_.AddSlab(slab); }
  Status Finish() { return samples_.Finish(); }

 private:
  explicit NpyStreamWriter(SampleStreamWriter samples) : samples_(std::move(samples)) {}
  SampleStreamWriter samples_;
};

// Writes an .npz archive (zip, deflate-compressed like np.savez_compressed's, at level 1) with three
// arrays: "volume" as in WriteNpy, "origin" (float64, shape (3,): the min corner of voxel
// (0, 0, 0)) and "voxel_size" (float64, shape ()). Voxel (x, y, z) has its center at
// origin + (x + 0.5, y + 0.5, z + 0.5) * voxel_size. The volume is compressed as it is made,
// one x slab at a time; the archive is assembled in memory and then written atomically. Errors:
// those of WriteNpy, INTERNAL for a failure inside the zip library.
Status WriteNpz(const std::string& path, const BitVolume& volume, const Grid& grid);

// The bytes of WriteNpy's file, produced on demand in order (header, then x slabs), so that a
// writer can stream them to a file or into a compressor without a dense copy of the volume.
class NpyVolumeBytes {
 public:
  explicit NpyVolumeBytes(const BitVolume& volume);

  uint64_t size() const { return header_.size() + uint64_t(slab_bytes_) * dims_.x; }
  // Copies up to `capacity` of the next bytes into `out`; returns how many (0 at the end).
  size_t Read(uint8_t* out, size_t capacity);

 private:
  const BitVolume& volume_;
  glm::uvec3 dims_;
  std::string header_;
  size_t slab_bytes_;
  std::vector<uint8_t> slab_;
  uint64_t position_ = 0;
  int64_t filled_slab_ = -1;  // which x slab slab_ holds
};

// A complete .npy file of a small float64 array of the given shape (empty: a scalar).
std::string NpyFloat64Array(const std::vector<double>& values, const std::vector<size_t>& shape);

}  // namespace voxel::io
