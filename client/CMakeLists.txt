# File formats the command-line client reads and writes.
add_library(voxel_client_io STATIC
  atomic_file.cc
  binvox_writer.cc
  mesh_loading.cc
  nrrd_writer.cc
  png_preview.cc
  raw_writer.cc
  volume_formats.cc
  vox_writer.cc
)
target_link_libraries(voxel_client_io PUBLIC voxel_common PRIVATE PNG::PNG)

add_executable(voxelize voxelize_main.cc)
target_link_libraries(voxelize PRIVATE voxel_client_io voxel_client voxel_engine)

# The one gRPC <-> voxel status mapping; its own target so the server can link it alone.
add_library(voxel_grpc_status STATIC grpc_status.cc)
target_link_libraries(voxel_grpc_status PUBLIC voxel_common gRPC::grpc++)

# The service's client library.
add_library(voxel_client STATIC voxelizer_client.cc)
target_link_libraries(voxel_client PUBLIC voxel_proto voxel_common voxel_grpc_status)
