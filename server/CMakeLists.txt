# The service: everything but main() in one library, so that tests start a server in-process.
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)

add_library(voxel_server STATIC
  bearer_tokens.cc
  call_registry.cc
  decode_executor.cc
  job_queue.cc
  logging.cc
  mesh_decoding.cc
  metrics.cc
  outcome_counters.cc
  pool_job.cc
  request_validation.cc
  server.cc
  server_credentials.cc
  server_config.cc
  service.cc
  slab_chunker.cc
  slab_stream.cc
  upload_watchdog.cc
  voxelize_call.cc
  wire_options.cc
  worker_warmup.cc
)
target_link_libraries(voxel_server PUBLIC
  voxel_engine voxel_proto voxel_rpc voxel_draco_codec gRPC::grpc++ gRPC::grpc++_reflection
  spdlog::spdlog fmt::fmt prometheus-cpp::pull OpenSSL::Crypto)
# CLI11 (header-only) parses the flags and the config file in server_config.cc only; the header
# does not expose it.
target_link_libraries(voxel_server PRIVATE CLI11::CLI11)
target_compile_definitions(voxel_server PRIVATE VOXEL_VERSION="${PROJECT_VERSION}")

add_executable(voxelizer-server main.cc)
target_link_libraries(voxelizer-server PRIVATE voxel_server)
