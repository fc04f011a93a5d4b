#include "io/volume_formats.h"

#include <array>
#include <cctype>
#include <cmath>
#include <utility>

#include "io/binvox_writer.h"
#include "io/npy_writer.h"
#include "io/nrrd_writer.h"
#include "io/png_preview.h"
#include "io/raw_writer.h"
#include "io/vdb_writer.h"
#include "io/vox_writer.h"

namespace voxel::io {
namespace {

struct FormatInfo {
  VolumeFormat format;
  std::string_view name;
  std::string_view extension;
};

constexpr std::array<FormatInfo, 8> kFormats = {{
    {VolumeFormat::kBinvox, "binvox", ".binvox"},
    {VolumeFormat::kVox, "vox", ".vox"},
    {VolumeFormat::kNrrd, "nrrd", ".nrrd"},
    {VolumeFormat::kRaw, "raw", ".raw"},
    {VolumeFormat::kPng, "png", ".png"},
    {VolumeFormat::kVdb, "vdb", ".vdb"},
    {VolumeFormat::kNpy, "npy", ".npy"},
    {VolumeFormat::kNpz, "npz", ".npz"},
}};

const FormatInfo& Info(VolumeFormat format) {
  for (const FormatInfo& info : kFormats)
    if (info.format == format) return info;
  return kFormats[0];  // unreachable: every enumerator is in the table
}

std::string KnownList(bool extensions) {
  std::string list;
  for (const FormatInfo& info : kFormats) {
    if (!list.empty()) list += ", ";
    list += extensions ? info.extension : info.name;
  }
  return list;
}

std::string Dims(glm::uvec3 d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

// A format's stream writer (a value type with Create, AddSlab, Finish) behind the interface.
template <typename Writer>
class StreamWriterOf final : public VolumeStreamWriter {
 public:
  explicit StreamWriterOf(Writer writer) : writer_(std::move(writer)) {}
  Status AddSlab(const BitVolume& slab) override { return writer_.AddSlab(slab); }
  Status Finish() override { return writer_.Finish(); }

 private:
  Writer writer_;
};

template <typename Writer>
StatusOr<std::unique_ptr<VolumeStreamWriter>> Wrap(StatusOr<Writer> created) {
  if (!created.ok()) return created.status();
  return std::unique_ptr<VolumeStreamWriter>(
      std::make_unique<StreamWriterOf<Writer>>(std::move(created).value()));
}

}  // namespace

StatusOr<VolumeFormat> ParseVolumeFormat(std::string_view name) {
  for (const FormatInfo& info : kFormats)
    if (info.name == name) return info.format;
  return InvalidArgument("unknown output format '" + std::string(name) +
                         "'; known: " + KnownList(false));
}

StatusOr<VolumeFormat> FormatFromPath(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash))
    return InvalidArgument("output " + path + " has no extension; known: " + KnownList(true));
  std::string extension = path.substr(dot);
  std::string lower = extension;
  for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
  for (const FormatInfo& info : kFormats)
    if (info.extension == lower) return info.format;
  return InvalidArgument("output " + path + ": unknown extension '" + extension +
                         "'; known: " + KnownList(true));
}

std::string_view FormatExtension(VolumeFormat format) { return Info(format).extension; }
std::string_view FormatName(VolumeFormat format) { return Info(format).name; }
bool FormatNeedsCubicGrid(VolumeFormat format) { return format == VolumeFormat::kBinvox; }

bool FormatTakesSurface(VolumeFormat format) { return format == VolumeFormat::kVdb; }

Status WriteVolume(const std::string& path, VolumeFormat format, const BitVolume& volume,
                   const Grid& grid, const VolumeMetadata& metadata, const BitVolume* surface) {
  switch (format) {
    case VolumeFormat::kBinvox: return WriteBinvox(path, volume, grid);
    case VolumeFormat::kVox: return WriteVox(path, volume, grid);
    case VolumeFormat::kNrrd: return WriteNrrd(path, volume, grid);
    case VolumeFormat::kRaw: return WriteRaw(path, volume, grid);
    case VolumeFormat::kPng: return WritePngPreview(path, volume, grid);
    case VolumeFormat::kVdb: return WriteVdb(path, volume, grid, metadata, surface);
    case VolumeFormat::kNpy: return WriteNpy(path, volume, grid);
    case VolumeFormat::kNpz: return WriteNpz(path, volume, grid);
  }
  return Internal("WriteVolume: unknown format");
}

bool FormatStreams(VolumeFormat format) {
  return format == VolumeFormat::kBinvox || format == VolumeFormat::kNrrd ||
         format == VolumeFormat::kNpy || format == VolumeFormat::kPng;
}

StatusOr<std::unique_ptr<VolumeStreamWriter>> CreateStreamWriter(const std::string& path,
                                                                 VolumeFormat format,
                                                                 const Grid& grid,
                                                                 const VolumeMetadata&) {
  switch (format) {
    case VolumeFormat::kBinvox: return Wrap(BinvoxStreamWriter::Create(path, grid));
    case VolumeFormat::kNrrd: return Wrap(NrrdStreamWriter::Create(path, grid));
    case VolumeFormat::kNpy: return Wrap(NpyStreamWriter::Create(path, grid));
    case VolumeFormat::kPng: return Wrap(PngPreviewStreamWriter::Create(path, grid));
    default: break;
  }
  return InvalidArgument(std::string(FormatName(format)) + " " + path +
                         ": this format is written from the whole volume, not slab by slab");
}

Status CheckWritableVolume(std::string_view format, const std::string& path,
                           const BitVolume& volume, const Grid& grid) {
  if (volume.dims() != grid.dims)
    return InvalidArgument(std::string(format) + " " + path + ": volume dims " +
                           Dims(volume.dims()) + " differ from grid dims " + Dims(grid.dims));
  return CheckWritableGrid(format, path, grid);
}

Status CheckWritableGrid(std::string_view format, const std::string& path, const Grid& grid) {
  const std::string at = std::string(format) + " " + path + ": ";
  if (grid.dims.x == 0 || grid.dims.y == 0 || grid.dims.z == 0)
    return InvalidArgument(at + "the grid is empty (" + Dims(grid.dims) + ")");
  if (!(grid.voxel_size > 0.0) || !std::isfinite(grid.voxel_size))
    return InvalidArgument(at + "voxel size must be positive and finite");
  if (!std::isfinite(grid.origin.x) || !std::isfinite(grid.origin.y) ||
      !std::isfinite(grid.origin.z))
    return InvalidArgument(at + "grid origin must be finite");
  return Status::Ok();
}

}  // namespace voxel::io
