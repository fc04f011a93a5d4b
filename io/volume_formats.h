// The output formats of the `voxelize` CLI: naming them, choosing one from a path, and writing a
// volume in one. Each format has its own writer (binvox_writer.h, vox_writer.h, nrrd_writer.h,
// raw_writer.h, png_preview.h, vdb_writer.h, npy_writer.h) that documents its conventions; this
// file only dispatches.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "io/volume_metadata.h"
#include "io/volume_stream_writer.h"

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

// Whether `format` can be written a slab at a time without the volume (binvox, nrrd, npy, png;
// not raw (x fastest), vox (256^3 models), vdb or npz).
bool FormatStreams(VolumeFormat format);
// A stream writer (volume_stream_writer.h) for `path` in `format`: the same file WriteVolume
// writes for the same voxels. Errors: those of the format's Create (e.g. binvox's non-cubic
// grid), and INVALID_ARGUMENT for a format that does not stream. `metadata` goes into the
// formats that carry it; none of the streaming ones does yet.
StatusOr<std::unique_ptr<VolumeStreamWriter>> CreateStreamWriter(const std::string& path,
                                                                 VolumeFormat format,
                                                                 const Grid& grid,
                                                                 const VolumeMetadata& metadata = {});

// The checks every writer makes first, so they agree: volume dims equal grid dims, no axis is
// zero, the voxel size is positive and finite, the origin is finite. INVALID_ARGUMENT naming
// `format` and `path` otherwise.
Status CheckWritableVolume(std::string_view format, const std::string& path,
                           const BitVolume& volume, const Grid& grid);
// The same checks without a volume, for a stream writer's Create.
Status CheckWritableGrid(std::string_view format, const std::string& path, const Grid& grid);

}  // namespace voxel::io
