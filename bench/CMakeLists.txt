add_executable(engine_bench engine_bench.cc)
target_link_libraries(engine_bench PRIVATE voxel_engine voxel_io CLI11::CLI11)

add_executable(winding_bench winding_bench.cc)
target_link_libraries(winding_bench PRIVATE voxel_winding voxel_io CLI11::CLI11)

add_executable(checksum_bench checksum_bench.cc)
target_link_libraries(checksum_bench PRIVATE voxel_common CLI11::CLI11 ZLIB::ZLIB PkgConfig::ISAL)
