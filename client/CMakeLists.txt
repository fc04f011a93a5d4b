# File formats the command-line client reads and writes.
add_library(voxel_client_io STATIC
  binvox_writer.cc
  mesh_loading.cc
)
target_link_libraries(voxel_client_io PUBLIC voxel_common)

add_executable(voxelize voxelize_main.cc)
target_link_libraries(voxelize PRIVATE voxel_client_io voxel_engine)
