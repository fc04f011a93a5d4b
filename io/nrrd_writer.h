// NRRD output (http://teem.sourceforge.net/nrrd/format.html), read by 3D Slicer, ParaView,
// ITK/SimpleITK, pynrrd and teem's unu: the volume with its placement in world space.
#pragma once

#include <string>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"

namespace voxel::io {

// Writes a NRRD0004 header then the samples: "type: uint8", "dimension: 3", "sizes: nx ny nz",
// "encoding: raw", "kinds: domain domain domain", "space dimension: 3",
// "space directions: (s,0,0) (0,s,0) (0,0,s)" with s = voxel_size, and "space origin" = the
// CENTER of voxel (0,0,0), origin + s/2 per axis (NRRD places samples at their centers, unlike
// Grid's min-corner origin). Samples are 0 = empty, 1 = solid, x fastest, then y, then z (NRRD's
// first axis is the fastest): the same bytes as WriteRaw (raw_writer.h). Doubles in %.17g.
// Written atomically. Errors: those of CheckWritableVolume (volume_formats.h) and AtomicFile.
Status WriteNrrd(const std::string& path, const BitVolume& volume, const Grid& grid);

}  // namespace voxel::io
