add_executable(engine_bench engine_bench.cc)
target_link_libraries(engine_bench PRIVATE voxel_engine voxel_io CLI11::CLI11)
