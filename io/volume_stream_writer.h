// Writing a volume a slab at a time, as the engine (or the server) makes it: x slabs 0, 1, ...,
// each a BitVolume of dims (1, ny, nz), without the whole volume in memory. The formats that can
// be written in that order (binvox, nrrd, npy, png) have a stream writer; volume_formats.h makes
// one by format (CreateStreamWriter) and says which formats have one (FormatStreams).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "common/bit_volume.h"
#include "common/status.h"
#include "io/atomic_file.h"

namespace voxel::io {

// Every stream writer's contract: AddSlab for each x slab in order, then Finish, which commits
// the file atomically (atomic_file.h): nothing is left under the path unless Finish succeeds,
// whatever happened before. A slab of other dims, one slab too many, or Finish before the last
// slab: INVALID_ARGUMENT (the file is not written). Not thread-safe; one caller at a time.
class VolumeStreamWriter {
 public:
  virtual ~VolumeStreamWriter() = default;
  virtual Status AddSlab(const BitVolume& slab) = 0;
  virtual Status Finish() = 0;
};

// Calls add(slab) for the x slabs of `volume` in order (one reused buffer of dims (1, ny, nz)),
// stopping at the first error, which it returns. How a whole-volume writer feeds its stream
// writer, so that both paths share one code.
Status ForEachSlab(const BitVolume& volume, const std::function<Status(const BitVolume&)>& add);

// A whole-volume writer in one line: feeds `volume` to the stream writer `created` (or returns
// its error), then finishes it. `volume` must have the dims the writer was created for.
template <typename StreamWriter>
Status WriteSlabs(const BitVolume& volume, StatusOr<StreamWriter> created) {
  if (!created.ok()) return created.status();
  StreamWriter& writer = *created;
  RETURN_IF_ERROR(ForEachSlab(volume, [&writer](const BitVolume& slab) { return writer.AddSlab(slab); }));
  return writer.Finish();
}

// The slab-order checks of a stream writer: Next counts a slab after checking its dims and that
// the grid has room for it; Done says whether all nx came. INVALID_ARGUMENT naming `format`.
class SlabOrder {
 public:
  SlabOrder(std::string_view format, glm::uvec3 dims) : format_(format), dims_(dims) {}
  Status Next(const BitVolume& slab);
  Status Done() const;
  uint32_t next_x() const { return next_x_; }
  const glm::uvec3& dims() const { return dims_; }

 private:
  std::string format_;
  glm::uvec3 dims_;
  uint32_t next_x_ = 0;
};

// A file of `header` followed by one uint8 per voxel (0 = empty, 1 = solid) in slab order: x
// slowest, then y, z fastest (byte index = z + nz * (y + ny * x)). The body of .npy (C order of
// shape (nx, ny, nz)) and of our .nrrd (sizes nz ny nx). Holds one slab's bytes.
class SampleStreamWriter {
 public:
  static StatusOr<SampleStreamWriter> Create(std::string_view format, const std::string& path,
                                             glm::uvec3 dims, std::string_view header);
  Status AddSlab(const BitVolume& slab);
  Status Finish();

 private:
  SampleStreamWriter(AtomicFile file, SlabOrder order);
  AtomicFile file_;
  SlabOrder order_;
  std::vector<uint8_t> samples_;
};

// The samples of x slab `x` of `volume` in that order: ny * nz bytes, y slowest, z fastest.
void SlabSamples(const BitVolume& volume, uint32_t x, uint8_t* out);

}  // namespace voxel::io
