// A PNG picture of a volume for a quick look (CI artifacts, bug reports): not a volume format,
// nothing reads it back into voxels.
#pragma once

#include <memory>
#include <string>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"

namespace voxel::io {

// Writes one 8-bit RGB image of four panels in a 2 x 2 layout, with a 2-pixel white gap between
// the columns and between the rows (and white where a panel is smaller than its cell):
//   top-left  "front": projection along z seen from +z; columns x, rows y, +y up.
//   top-right "side":  projection along x seen from -x; columns z, rows y, +y up.
//   bottom-left "top": projection along y seen from +y; columns x, rows z, +z down.
//   bottom-right: the slice z = nz / 2, oriented like "front".
// Each panel sits at the top-left corner of its cell; cells are as wide and tall as the widest
// and tallest panel in their column and row, so the image is (nx + max(nx, nz)) * scale + 2
// wide and (ny + max(ny, nz)) * scale + 2 tall (with pooling, below: each n is ceil(n / k)).
// In the projections a ray that meets a solid voxel is orange, brighter the nearer the first
// solid voxel is to the viewer (depth shading, so the shape reads); a ray through empty space
// is kPreviewEmptyRgb. In the slice a solid voxel is kPreviewSliceRgb, an empty one
// kPreviewEmptyRgb.
// Size: every voxel becomes scale x scale pixels, scale = ceil(256 / longest axis) so that small
// volumes give panels of about 256 px, capped so that no image side exceeds 2048 px. When even
// scale 1 is too big, each pixel covers a k x k block of rays (the smallest k that fits) and
// shows the nearest solid voxel among them (max-pooling, so thin parts stay visible).
// Written atomically. Errors: those of CheckWritableVolume (volume_formats.h) and AtomicFile;
// INTERNAL if libpng fails.
Status WritePngPreview(const std::string& path, const BitVolume& volume, const Grid& grid);

// The same image made a slab at a time: the panels are projections kept as the slabs arrive
// (each pooled as it is filled; a "covered" mask of nz * ny bits for the side view), painted and
// encoded at Finish. Holds the panels' depths (4 bytes a pixel before scaling), never the
// volume; the contract of VolumeStreamWriter (volume_stream_writer.h). Create's errors: those of
// CheckWritableGrid and AtomicFile; Finish's: those of WritePngPreview.
class PngPreviewStreamWriter {
 public:
  static StatusOr<PngPreviewStreamWriter> Create(const std::string& path, const Grid& grid);
  PngPreviewStreamWriter(PngPreviewStreamWriter&&) noexcept;
  PngPreviewStreamWriter& operator=(PngPreviewStreamWriter&&) noexcept;
  ~PngPreviewStreamWriter();

  Status AddSlab(const BitVolume& slab);
  Status Finish();

 private:
  struct State;
  explicit PngPreviewStreamWriter(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

inline constexpr unsigned char kPreviewEmptyRgb[3] = {24, 24, 32};
inline constexpr unsigned char kPreviewSliceRgb[3] = {240, 240, 240};

}  // namespace voxel::io
