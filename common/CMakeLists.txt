# The vocabulary every other folder shares: status, mesh, grid, bit volume, RLE codec and
# checksum, flag-named files. Depends on nothing of ours.
add_library(voxel_common STATIC
  bit_volume.cc
  flag_files.cc
  grid.cc
  mesh.cc
  rle.cc
  status.cc
  uv_sphere.cc
)
# The wire's crc32 by ISA-L (libisal-dev): zlib's values, several times faster (rle.cc).
target_link_libraries(voxel_common PUBLIC glm::glm nlohmann_json::nlohmann_json PRIVATE PkgConfig::ISAL)
