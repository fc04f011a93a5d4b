#include "io/raw_writer.h"

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <vector>

#include "common/json_dump.h"
#include "io/volume_formats.h"

namespace voxel::io {
namespace {

std::string Sidecar(const BitVolume& volume, const Grid& grid) {
  const glm::uvec3 d = grid.dims;
  const nlohmann::ordered_json sidecar = {
      {"dims", {d.x, d.y, d.z}},
      {"origin", {grid.origin.x, grid.origin.y, grid.origin.z}},
      {"voxel_size", grid.voxel_size},
      {"order", "x-fastest"},
      {"index", "x + nx * (y + ny * z)"},
      {"dtype", "uint8"},
      {"values", {{"empty", 0}, {"solid", 1}}},
      {"solid_voxels", volume.Count()},
  };
  return DumpJson(sidecar, 2) + "\n";
}

}  // namespace

void WriteXFastestSamples(const BitVolume& volume, AtomicFile& file) {
  // The volume's rows run along y for each (x, z); the output wants x fastest, so each z slice
  // is scattered from the rows' set bits into a zeroed buffer.
  const glm::uvec3 d = volume.dims();
  std::vector<uint8_t> slice(size_t(d.x) * d.y);
  for (uint32_t z = 0; z < d.z; ++z) {
    std::fill(slice.begin(), slice.end(), 0);
    for (uint32_t x = 0; x < d.x; ++x) {
      const uint64_t* row = volume.Row(x, z);
      for (size_t w = 0; w < volume.row_words(); ++w)
        for (uint64_t bits = row[w]; bits != 0; bits &= bits - 1) {
          const size_t y = w * 64 + size_t(std::countr_zero(bits));
          slice[y * d.x + x] = 1;
        }
    }
    file.Write(slice.data(), slice.size());
  }
}

Status WriteRaw(const std::string& path, const BitVolume& volume, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableVolume("raw", path, volume, grid));
  const std::string sidecar_path = path + ".json";
  ASSIGN_OR_RETURN(AtomicFile data, AtomicFile::Create(path));
  ASSIGN_OR_RETURN(AtomicFile sidecar, AtomicFile::Create(sidecar_path));
  WriteXFastestSamples(volume, data);
  sidecar.Write(Sidecar(volume, grid));
  RETURN_IF_ERROR(sidecar.Commit());
  const Status committed = data.Commit();
  if (!committed.ok()) ::unlink(sidecar_path.c_str());
  return committed;
}

}  // namespace voxel::io
