find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per folder keeps link time low on 2 cores.
add_executable(common_tests
  common/bit_volume_test.cc
  common/grid_test.cc
  common/shapes_test.cc
)
target_link_libraries(common_tests PRIVATE voxel_common GTest::gtest_main)
gtest_discover_tests(common_tests DISCOVERY_TIMEOUT 60)

add_executable(gpu_tests
  gpu/mesh_prep_test.cc
  gpu/pass_plan_test.cc
)
target_link_libraries(gpu_tests PRIVATE voxel_engine GTest::gtest_main)
target_compile_definitions(gpu_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data")
gtest_discover_tests(gpu_tests DISCOVERY_TIMEOUT 60)

add_executable(client_tests
  client/binvox_writer_test.cc
  client/mesh_loading_test.cc
)
# draco::draco directly: the tests encode point clouds and position-less meshes themselves.
target_link_libraries(client_tests PRIVATE voxel_client_io draco::draco GTest::gtest_main)
target_compile_definitions(client_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data")
gtest_discover_tests(client_tests DISCOVERY_TIMEOUT 60)

# Tests that need an EGL device (named *_gl_test; they skip with a reason when none exists).
add_executable(gl_tests
  gpu/egl_display_gl_test.cc
  gpu/context_pool_gl_test.cc
  gpu/gl_vs_cpu_gl_test.cc
)
target_link_libraries(gl_tests PRIVATE voxel_engine voxel_client_io GTest::gtest_main)
target_compile_definitions(gl_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data")
gtest_discover_tests(gl_tests DISCOVERY_TIMEOUT 120)

add_executable(engine_tests
  gpu/context_pool_test.cc
  gpu/voxelizer_test.cc
)
target_link_libraries(engine_tests PRIVATE voxel_engine GTest::gtest_main)
gtest_discover_tests(engine_tests DISCOVERY_TIMEOUT 60)
