#include "io/nrrd_writer.h"

#include <cstdio>

#include "io/volume_formats.h"

namespace voxel::io {

StatusOr<NrrdStreamWriter> NrrdStreamWriter::Create(const std::string& path, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableGrid("nrrd", path, grid));
  const glm::dvec3 first_center = grid.Center(0, 0, 0);
  const double s = grid.voxel_size;
  char header[1024];
  const int n = std::snprintf(header, sizeof header,
                              "NRRD0004\n"
                              "# voxelize: 1 = solid, 0 = empty; axes z y x (x slowest)\n"
                              "type: uint8\n"
                              "dimension: 3\n"
                              "sizes: %u %u %u\n"
                              "kinds: domain domain domain\n"
                              "encoding: raw\n"
                              "space dimension: 3\n"
                              "space directions: (0,0,%.17g) (0,%.17g,0) (%.17g,0,0)\n"
                              "space origin: (%.17g,%.17g,%.17g)\n"
                              "\n",
                              grid.dims.z, grid.dims.y, grid.dims.x, s, s, s, first_center.x,
                              first_center.y, first_center.z);
  if (n <= 0 || size_t(n) >= sizeof header) return Internal("nrrd: header does not fit");
  ASSIGN_OR_RETURN(SampleStreamWriter samples,
                   SampleStreamWriter::Create("nrrd " + path, path, grid.dims,
                                              std::string_view(header, size_t(n))));
  return NrrdStreamWriter(std::move(samples));
}

Status WriteNrrd(const std::string& path, const BitVolume& volume, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableVolume("nrrd", path, volume, grid));
  return WriteSlabs(volume, NrrdStreamWriter::Create(path, grid));
}

}  // namespace voxel::io
