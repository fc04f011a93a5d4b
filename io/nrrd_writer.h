// NRRD output (http://teem.sourceforge.net/nrrd/format.html), read by 3D Slicer, ParaView,
// ITK/SimpleITK, pynrrd and teem's unu: the volume with its placement in world space.
#pragma once

#include <string>
#include <utility>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "io/volume_stream_writer.h"

namespace voxel::io {

// Writes a NRRD0004 header then the samples: "type: uint8", "dimension: 3", "sizes: nz ny nx",
// "encoding: raw", "kinds: domain domain domain", "space dimension: 3",
// "space directions: (0,0,s) (0,s,0) (s,0,0)" with s = voxel_size, and "space origin" = the
// CENTER of voxel (0,0,0), origin + s/2 per axis (NRRD places samples at their centers, unlike
// Grid's min-corner origin). Samples are 0 = empty, 1 = solid in slab order: z fastest, then y,
// then x (NRRD's first axis is the fastest, so its axes are z, y, x; the space directions map
// them back to world x, y, z, and readers that honour them (pynrrd with its header, ITK, Slicer)
// place every voxel where the grid has it). The bytes after the header are those of .npy
// (npy_writer.h). Doubles in %.17g. Written atomically. Errors: those of CheckWritableVolume
// (volume_formats.h) and AtomicFile.
Status WriteNrrd(const std::string& path, const BitVolume& volume, const Grid& grid);

// The same file a slab at a time, holding one slab's samples (ny * nz bytes): the contract of
// VolumeStreamWriter (volume_stream_writer.h). Create's errors: those of CheckWritableGrid and
// AtomicFile.
class NrrdStreamWriter {
 public:
  static StatusOr<NrrdStreamWriter> Create(const std::string& path, const Grid& grid);
  Status AddSlab(const BitVolume& slab) { return samples_.AddSlab(slab); }
  Status Finish() { return samples_.Finish(); }

 private:
  explicit NrrdStreamWriter(SampleStreamWriter samples) : samples_(std::move(samples)) {}
  SampleStreamWriter samples_;
};

}  // namespace voxel::io
