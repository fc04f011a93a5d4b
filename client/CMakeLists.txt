# lib/: the service's client library (calls, channel security, health check, job settings,
# upload encoding). Links no CLI code, so other programs can embed it.
add_library(voxel_client STATIC
  lib/channel_security.cc
  lib/health_check.cc
  lib/job_settings.cc
  lib/split_job.cc
  lib/upload_encoding.cc
  lib/voxelizer_client.cc
)
# voxel_mesh_prep: the upload encoding checks faces and parts with the engine's own PrepareMesh.
target_link_libraries(voxel_client PUBLIC voxel_proto voxel_common voxel_rpc
                      PRIVATE voxel_draco_codec voxel_mesh_prep)

# cli/: the `voxelize` command's parts: flags, file plan, batch runner, retries, progress.
add_library(voxel_cli STATIC
  cli/batch_runner.cc
  cli/cli_options.cc
  cli/file_plan.cc
  cli/file_voxelizer.cc
  cli/flag_rules.cc
  cli/interrupt_handler.cc
  cli/progress_display.cc
  cli/retry_policy.cc
  cli/security_flags.cc
)
# CLI11::CLI11 PUBLIC: flag_rules.h and security_flags.h, which voxel_load uses too, are CLI11's.
target_link_libraries(voxel_cli PUBLIC voxel_io voxel_client voxel_engine CLI11::CLI11)

add_executable(voxelize cli/voxelize_main.cc)
target_link_libraries(voxelize PRIVATE voxel_cli)

# load/: `voxelize-load`: the load generator, the requests it must see refused, its report.
add_library(voxel_load STATIC
  load/invalid_requests.cc
  load/latency_stats.cc
  load/load_generator.cc
  load/load_options.cc
  load/load_report.cc
)
target_link_libraries(voxel_load PUBLIC voxel_cli)
add_executable(voxelize-load load/load_main.cc)
target_link_libraries(voxelize-load PRIVATE voxel_load)
