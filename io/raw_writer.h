// Raw output: the voxels as bare bytes plus a JSON sidecar saying how to read them, for numpy
// (np.fromfile(p, np.uint8).reshape(nz, ny, nx)), ParaView's raw reader and ad-hoc scripts.
#pragma once

#include <string>

#include "io/atomic_file.h"
#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"

namespace voxel::io {

// Writes PATH with one uint8 per voxel, 0 = empty and 1 = solid, x fastest, then y, then z
// (byte index = x + nx * (y + ny * z)), and PATH + ".json" with keys "dims" [nx, ny, nz],
// "origin" (min corner of voxel (0,0,0)), "voxel_size", "order": "x-fastest", "dtype": "uint8",
// "values" {"empty": 0, "solid": 1} and "solid_voxels"; doubles in %.17g, so they read back
// exactly. Both files are written atomically, the sidecar committed first, so that a .raw file
// is never without its description; if the data then fails, the new sidecar is removed.
// Errors: those of CheckWritableVolume (volume_formats.h) and AtomicFile, naming the path.
Status WriteRaw(const std::string& path, const BitVolume& volume, const Grid& grid);

// The byte stream of WriteRaw, appended to `file` one z slice at a time, so that memory stays
// at nx * ny bytes. (x fastest needs the whole volume; NRRD's data is in slab order instead.)
void WriteXFastestSamples(const BitVolume& volume, AtomicFile& file);

}  // namespace voxel::io
