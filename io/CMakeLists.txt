# Files in and out: Draco encode/decode (the wire's mesh format, also the server's), mesh files
# (our OBJ parser, Assimp) and volume writers. Depends on common/ only, so the engine's tests and
# bench load meshes without the client.
add_library(voxel_draco_codec STATIC draco_decoding.cc draco_encoding.cc draco_header.cc)
target_link_libraries(voxel_draco_codec PUBLIC voxel_common PRIVATE draco::draco)

add_library(voxel_io STATIC
  assimp_hazards.cc
  assimp_loading.cc
  atomic_file.cc
  binvox_writer.cc
  mesh_loading.cc
  npy_writer.cc
  nrrd_writer.cc
  png_preview.cc
  raw_writer.cc
  volume_formats.cc
  vdb_writer.cc
  volume_stream_writer.cc
  vox_writer.cc
)
target_link_libraries(voxel_io PUBLIC voxel_common voxel_draco_codec PRIVATE PNG::PNG assimp::assimp
                      OpenVDB::openvdb PkgConfig::LIBZIP)
