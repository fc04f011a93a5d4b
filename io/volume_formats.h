// The output formats of the `voxelize` CLI: naming them, choosing one from a path, and writing a
// volume in one. Each format has its own writer (binvox_writer.h, vox_writer.h, nrrd_writer.h,
// raw_writer.h, png_preview.h, vdb_writer.h, npy_writer.h) that documents its conventions; this
// file only dispatches.
#pragma once

#include <string>
#include <string_view>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "io/volume_metadata.h"

namespace voxel::io {

enum class VolumeFormat { kBinvox, kVox, kNrrd, kRaw, kPng, kVdb, kNpy, kNpz };

// "binvox", "vox", "nrrd", "raw", "png", "vdb", "npy", "npz" (exact, lower case). Unknown: INVALID_ARGUMENT listing
// the known names.
StatusOr<VolumeFormat> ParseVolumeFormat(std::string_view name);
// From the extension after the last '.', case-insensitive (".BINVOX" is binvox). A missing or
// unknown extension: INVALID_ARGUMENT naming it and listing the known ones.
StatusOr<VolumeFormat> FormatFromPath(const std::string& path);
// The lower-case extension with its dot, e.g. ".binvox".
std::string_view FormatExtension(VolumeFormat format);
std::string_view FormatName(VolumeFormat format);
// Whether the grid must be fitted with nx == ny == nz (binvox has one size for all axes).
bool FormatNeedsCubicGrid(VolumeFormat format);

// Writes `volume` to `path` in `format`, atomically. Errors are those of the format's writer.
// `metadata` goes into the formats that carry it (vdb) and is ignored by the others; so does
// `surface` (solid+surface mode: the surface voxels alone, a second grid of a .vdb).
Status WriteVolume(const std::string& path, VolumeFormat format, const BitVolume& volume,
                   const Grid& grid, const VolumeMetadata& metadata = {},
                   const BitVolume* surface = nullptr);
// Whether `format` writes a separate surface volume when WriteVolume is given one.
bool FormatTakesSurface(VolumeFormat format);

// The checks every writer makes first, so they agree: volume dims equal grid dims, no axis is
// zero, the voxel size is positive and finite, the origin is finite. INVALID_ARGUMENT naming
// `format` and `path` otherwise.
Status CheckWritableVolume(std::string_view format, const std::string& path,
                           const BitVolume& volume, const Grid& grid);

}  // namespace voxel::io
