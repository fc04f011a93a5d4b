// MagicaVoxel .vox output (version 150; ephtracy/voxel-model MagicaVoxel-file-format-vox.txt and
// -vox-extension.txt), for viewing and editing in MagicaVoxel, Goxel, Blender importers.
#pragma once

#include <string>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"

namespace voxel::io {

// Axes: .vox is z-up and our meshes are y-up, so our voxel (x, y, z) is written at vox
// (x, z, y): vox x = x, vox y = z, vox z = y. This is the swap the format's own notes suggest
// ("assemble as (x, z, y) for Y-up"), so readers that follow them get our axes back.
//
// A model holds at most 256 voxels per axis, so the volume is cut into blocks of at most 256^3
// (vox axes), one SIZE + XYZI model per block, every block written even when empty (0 voxels)
// so that the model sizes cover the whole grid. Models are placed by a scene graph: root nTRN
// (id 0) -> nGRP (id 1) -> per model m an nTRN (id 2 + 2m, layer 0) whose frame attribute "_t"
// is the block's min corner + floor(size / 2) per vox axis (MagicaVoxel anchors a model's
// translation at that center voxel) -> nSHP (id 3 + 2m) -> model m. So a voxel at position v
// within model m lies at world vox coordinates _t - floor(size / 2) + v, which is the swapped
// grid index above. One LAYR (id 0) and an RGBA palette follow; every solid voxel has colour
// index 1. The grid's origin and voxel size are not stored (.vox has no units).
//
// Written atomically. Errors: those of CheckWritableVolume (volume_formats.h) and AtomicFile;
// RESOURCE_EXHAUSTED when the voxels (4 bytes each) would overflow the format's 32-bit sizes.
Status WriteVox(const std::string& path, const BitVolume& volume, const Grid& grid);

}  // namespace voxel::io
