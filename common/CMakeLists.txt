add_library(voxel_common STATIC
  bit_volume.cc
  draco_decoding.cc
  draco_encoding.cc
  flag_files.cc
  grid.cc
  mesh.cc
  rle.cc
  shapes.cc
  status.cc
)
target_link_libraries(voxel_common PUBLIC glm::glm PRIVATE draco::draco ZLIB::ZLIB)
