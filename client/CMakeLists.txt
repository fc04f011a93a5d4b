# File formats the command-line client reads and writes.
add_library(voxel_client_io STATIC
  assimp_hazards.cc
  assimp_loading.cc
  atomic_file.cc
  binvox_writer.cc
  mesh_loading.cc
  nrrd_writer.cc
  png_preview.cc
  raw_writer.cc
  upload_encoding.cc
  volume_formats.cc
  vox_writer.cc
)
# voxel_mesh_prep: the upload encoding checks faces and parts with the engine's own PrepareMesh.
target_link_libraries(voxel_client_io PUBLIC voxel_common
                      PRIVATE voxel_mesh_prep PNG::PNG assimp::assimp)

# The `voxelize` command's parts: flags, file plan, batch runner, retries, progress.
add_library(voxel_cli STATIC
  batch_runner.cc
  cli_options.cc
  file_plan.cc
  file_voxelizer.cc
  flag_values.cc
  json_text.cc
  progress_display.cc
  retry_policy.cc
)
target_link_libraries(voxel_cli PUBLIC voxel_client_io voxel_client voxel_engine)

add_executable(voxelize voxelize_main.cc)
target_link_libraries(voxelize PRIVATE voxel_cli)

# `voxelize-load`: the load generator and its report.
add_library(voxel_load STATIC latency_stats.cc load_generator.cc load_report.cc)
target_link_libraries(voxel_load PUBLIC voxel_cli)
add_executable(voxelize-load load_main.cc)
target_link_libraries(voxelize-load PRIVATE voxel_load)

# The one gRPC <-> voxel status mapping; its own target so the server can link it alone.
add_library(voxel_grpc_status STATIC grpc_status.cc)
target_link_libraries(voxel_grpc_status PUBLIC voxel_common gRPC::grpc++)

# The service's client library.
add_library(voxel_client STATIC channel_security.cc health_check.cc invalid_requests.cc job_settings.cc
            voxelizer_client.cc)
target_link_libraries(voxel_client PUBLIC voxel_proto voxel_common voxel_grpc_status)
