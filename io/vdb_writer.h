// OpenVDB output (https://www.openvdb.org), the volume format of Houdini, Blender and the
// film/VFX tools: the volume as a sparse fog grid placed in world units.
#pragma once

#include <string>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "io/volume_metadata.h"

namespace voxel::io {

// Writes one FloatGrid of class "fog volume": 1.0 and active where a voxel is solid, background
// 0.0 and inactive elsewhere (Houdini and Blender import a 0/1 fog grid as a density volume; a
// BoolGrid they do not all read). The grid is named "surface" in surface mode and "solid"
// otherwise (solid+surface mode: the union, the volume as voxelized). With `surface` (solid+
// surface mode: the surface voxels alone, same dims), a second grid "surface" holds it. Voxel (i, j, k) of the grid is our (x, y, z); the
// transform is linear with scale voxel_size and translation origin + voxel_size / 2, so that
// index-to-world puts each voxel's center where the Grid has it. Metadata: "voxelize_source",
// "voxelize_mode", "voxelize_method", "voxelize_vote" (strings), "voxelize_groups",
// "voxelize_solid_voxels" (int64), "voxelize_dims" (vec3i). Built sparsely from the rows:
// all-solid 8^3 blocks become tiles, then constant nodes are pruned into larger tiles.
// Written atomically (blosc-compressed, OpenVDB's default). Errors: those of
// CheckWritableVolume (volume_formats.h) and AtomicFile, INTERNAL for an OpenVDB exception.
Status WriteVdb(const std::string& path, const BitVolume& volume, const Grid& grid,
                const VolumeMetadata& metadata, const BitVolume* surface = nullptr);

}  // namespace voxel::io
