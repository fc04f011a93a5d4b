find_package(GTest REQUIRED)
include(GoogleTest)

if(VOXEL_ASAN)
  # In every test executable: keeps Mesa's GL driver loaded so that LeakSanitizer still sees its
  # globals at exit (see the file). It uses EGL only where the executable links libEGL itself.
  # Must come before the first add_executable.
  add_library(voxel_lsan_keep_gl_driver OBJECT lsan_keep_gl_driver.cc)
  target_link_libraries(voxel_lsan_keep_gl_driver PUBLIC GTest::gtest ${CMAKE_DL_LIBS})
  link_libraries(voxel_lsan_keep_gl_driver)
endif()

# One executable per folder keeps link time low on 2 cores.
# Analytic test geometry (spheres, boxes, tori, ...) with its own tests; linked by the tests only.
add_library(voxel_test_shapes STATIC support/shapes.cc)
target_link_libraries(voxel_test_shapes PUBLIC voxel_common)

add_executable(common_tests
  common/bit_volume_test.cc
  common/grid_test.cc
  common/json_dump_test.cc
  common/rle_test.cc
  common/status_test.cc
  support/shapes_test.cc
)
# ZLIB::ZLIB directly: the tests check VolumeCrc32 against zlib's crc32 of PackBits().
target_link_libraries(common_tests PRIVATE voxel_common voxel_test_shapes ZLIB::ZLIB GTest::gtest_main)
gtest_discover_tests(common_tests DISCOVERY_TIMEOUT 60)

add_executable(gpu_tests
  gpu/mesh_prep_test.cc
  gpu/pass_plan_test.cc
  gpu/vote_test.cc
  gpu/winding/winding_vote_test.cc
)
target_link_libraries(gpu_tests PRIVATE voxel_engine voxel_io voxel_test_shapes GTest::gtest_main)
target_compile_definitions(gpu_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data")
gtest_discover_tests(gpu_tests DISCOVERY_TIMEOUT 60)

# The generalized winding number evaluator (gpu/winding), fast against exact; label tsan: its
# concurrency test.
add_executable(winding_tests gpu/winding/fast_winding_number_test.cc)
target_link_libraries(winding_tests PRIVATE voxel_winding voxel_io voxel_test_shapes GTest::gtest_main)
target_compile_definitions(winding_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data"
                           VOXEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(winding_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS tsan)

# File formats in and out, without the client.
add_executable(io_tests
  io/assimp_loading_test.cc
  io/atomic_file_test.cc
  io/binvox_writer_test.cc
  io/draco_header_test.cc
  io/mesh_loading_test.cc
  io/vdb_npy_writer_test.cc
  io/volume_formats_test.cc
)
# draco::draco directly: the tests encode point clouds and position-less meshes themselves.
# PNG::PNG directly: the tests read the previews back with libpng; OpenVDB: its reader reads the .vdb.
target_link_libraries(io_tests PRIVATE voxel_io voxel_test_shapes draco::draco PNG::PNG OpenVDB::openvdb
                      GTest::gtest_main)
target_compile_definitions(io_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data")
gtest_discover_tests(io_tests DISCOVERY_TIMEOUT 60)

# The command-line tools' parts (cli/, load/) and the upload encoding (lib/).
add_executable(client_tests
  client/cli/cli_options_test.cc
  client/cli/file_plan_test.cc
  client/cli/retry_and_progress_test.cc
  client/lib/upload_encoding_test.cc
  client/load/load_options_test.cc
  client/load/load_report_test.cc
)
# voxel_engine directly: the upload tests compare meshes through gpu::PrepareMesh, and the CLI
# tests run the engine.
target_link_libraries(client_tests PRIVATE voxel_load voxel_cli voxel_io voxel_engine voxel_test_shapes
                      voxel_draco_codec GTest::gtest_main)
target_compile_definitions(client_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data")
gtest_discover_tests(client_tests DISCOVERY_TIMEOUT 60)

# Tests that need an EGL device (named *_gl_test; they skip with a reason when none exists).
add_executable(gl_tests
  gpu/context_pool_gl_test.cc
  gpu/gl/egl_display_gl_test.cc
  gpu/gl/gl_device_vote_gl_test.cc
  gpu/gl/gl_errors_gl_test.cc
  gpu/gl/gl_vs_cpu_gl_test.cc
)
target_link_libraries(gl_tests PRIVATE voxel_engine voxel_io voxel_test_shapes GTest::gtest_main)
target_compile_definitions(gl_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data")
# Label tsan: the tests SANITIZE=thread bash scripts/test.sh runs (the pool, the engine, the server).
gtest_discover_tests(gl_tests DISCOVERY_TIMEOUT 120 PROPERTIES LABELS tsan)

add_executable(engine_tests
  gpu/context_pool_test.cc
  gpu/cpu/crossing_sweep_test.cc
  gpu/job_memory_test.cc
  gpu/parallel_for_test.cc
  gpu/voxelizer_test.cc
)
target_link_libraries(engine_tests PRIVATE voxel_engine voxel_io voxel_test_shapes GTest::gtest_main)
target_compile_definitions(engine_tests PRIVATE VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data"
                           VOXEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(engine_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS tsan)

# The client library against an in-process fake server (the real one is tested in server/).
add_executable(service_tests
  client/lib/voxelizer_client_test.cc
  rpc/grpc_status_test.cc
)
target_link_libraries(service_tests PRIVATE voxel_client GTest::gtest_main)
gtest_discover_tests(service_tests DISCOVERY_TIMEOUT 60)

# The server: unit tests of its parts, the service over 127.0.0.1, draining, the real binary
# under SIGTERM, and the GL backend behind the service (skips without an EGL device).
add_executable(server_tests
  server/bearer_tokens_test.cc
  server/decompression_bomb_test.cc
  server/drain_test.cc
  server/egl_devices_gl_test.cc
  server/fault_injection_test.cc
  server/metrics_test.cc
  server/job_queue_test.cc
  server/logging_test.cc
  server/mesh_decoding_test.cc
  server/request_validation_test.cc
  server/server_config_test.cc
  server/server_gl_test.cc
  server/sigterm_test.cc
  server/standard_services_test.cc
  server/upload_limits_test.cc
  server/slab_chunker_test.cc
  server/slab_stream_test.cc
  server/split_job_test.cc
  server/voxelize_service_test.cc
  server/worker_warmup_test.cc
)
# draco::draco directly: the tests encode their meshes (and point clouds) themselves.
target_link_libraries(server_tests PRIVATE voxel_server voxel_client voxel_load voxel_test_shapes voxel_draco_codec draco::draco GTest::gtest_main)
target_compile_definitions(server_tests PRIVATE
  VOXEL_TEST_DATA="${CMAKE_SOURCE_DIR}/tests/data"
  VOXELIZER_SERVER_BINARY="$<TARGET_FILE:voxelizer-server>"
  VOXELIZE_CLI_BINARY="$<TARGET_FILE:voxelize>")
add_dependencies(server_tests voxelizer-server voxelize)
gtest_discover_tests(server_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS tsan)

# The command-line client against a real server process.
add_test(NAME CliServerEndToEnd
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/cli_server_e2e_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(CliServerEndToEnd PROPERTIES TIMEOUT 120)

# The server's raised open-file limit, with more idle connections than the soft limit it got.
add_test(NAME ServerFdLimitEndToEnd
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/fd_limit_e2e_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(ServerFdLimitEndToEnd PROPERTIES TIMEOUT 120)

# One job split into x ranges over two real server processes, retried ranges included.
add_test(NAME CliSplitEndToEnd
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/cli_split_e2e_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(CliSplitEndToEnd PROPERTIES TIMEOUT 180)

# The command line's batch mode, formats and retries against a real server process.
add_test(NAME CliBatchEndToEnd
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/cli_batch_e2e_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(CliBatchEndToEnd PROPERTIES TIMEOUT 300)

# SIGINT and SIGTERM in the middle of a batch or a streamed binvox: no temporary left behind.
add_test(NAME CliInterruptEndToEnd
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/cli_interrupt_e2e_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(CliInterruptEndToEnd PROPERTIES TIMEOUT 120)

# voxelize-load: the bounded smoke run, and errors showing in its report and exit code.
add_test(NAME LoadEndToEnd
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/load_e2e_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(LoadEndToEnd PROPERTIES TIMEOUT 300)

# deploy/ against the programs: rendered overlays, yamllint, ports, probes, flags, drain timeout.
# Debian's python3 (with python3-yaml), not whatever python3 comes first on PATH.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME DeployManifests
         COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/deploy/check_manifests.py ${CMAKE_SOURCE_DIR}
                 $<TARGET_FILE:voxelizer-server> $<TARGET_FILE:voxelize-load>)

# scripts/gpu-check.sh in its quick form on llvmpipe (a GPU host runs it in full, see
# docs/deploy.md): it passes and writes its report as JSON. Without --software, on a machine with
# no NVIDIA EGL device, it stops at once, non-zero, saying so (skipped where there is one).
add_test(NAME GpuCheckSoftwareQuick
         COMMAND bash -c [=[bash "$0" --software --quick --no-build --build "$1" --out "$1/gpu-check" &&
                            "$2" -c 'import json, sys; r = json.load(open(sys.argv[1])); assert r["ok"], r' \
                              "$1/gpu-check/gpu-check.json"]=]
                 ${CMAKE_SOURCE_DIR}/scripts/gpu-check.sh ${CMAKE_BINARY_DIR} ${SYSTEM_PYTHON3})
# Its programs run Mesa's driver without the test executables' pinning (lsan_keep_gl_driver.cc),
# so LeakSanitizer cannot tell the driver's memory from ours there: leaks are the test
# executables' to find. The last detect_leaks in ASAN_OPTIONS wins.
set_tests_properties(GpuCheckSoftwareQuick PROPERTIES TIMEOUT 120
                     ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::detect_leaks=0")
add_test(NAME GpuCheckWithoutNvidiaStopsEarly
         COMMAND bash -c [=["$1/bench/engine_bench" --list-devices --json | grep -q '"nvidia":true' && exit 77
                            out=$(bash "$0" --no-build --build "$1" --out "$1/gpu-check-no-nvidia" 2>&1)
                            rc=$?; echo "$out"
                            [ $rc != 0 ] && grep -q "no NVIDIA EGL device" <<< "$out"]=]
                 ${CMAKE_SOURCE_DIR}/scripts/gpu-check.sh ${CMAKE_BINARY_DIR})
set_tests_properties(GpuCheckWithoutNvidiaStopsEarly PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77)

# .npy, .npz and .vdb from the CLI read back by numpy and OpenVDB's own Python module.
add_test(NAME NumpyAndVdbReadBack
         COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/io/numpy_vdb_readback_test.py
                 $<TARGET_FILE:voxelize> ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(NumpyAndVdbReadBack PROPERTIES TIMEOUT 120)

# TLS, mutual TLS and bearer tokens between the real programs, with openssl-made certificates.
add_test(NAME SecurityEndToEnd
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/security_e2e_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(SecurityEndToEnd PROPERTIES TIMEOUT 300)

# The soak's short form (60 s at saturation, valid and invalid calls, clients killed mid-call).
# Alone: it saturates both cores by design, which would slow the timing-bound tests beside it.
# Under ASan its RSS is reported, not judged (the allocator's quarantine grows by design).
if(VOXEL_ASAN)
  set(soak_check_memory 0)
else()
  set(soak_check_memory 1)
endif()
add_test(NAME SoakShort
         COMMAND ${CMAKE_COMMAND} -E env SOAK_SECONDS=60 SOAK_CHECK_MEMORY=${soak_check_memory}
                 bash ${CMAKE_CURRENT_SOURCE_DIR}/e2e/soak_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR}/tests/data)
set_tests_properties(SoakShort PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# The sweep's memory estimate against a fresh process's peak RSS (sanitizers change the RSS).
if(NOT VOXEL_SANITIZE)
  add_test(NAME StreamedPeakRssWithinEstimate
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/gpu/streamed_peak_rss_test.py
                   $<TARGET_FILE:engine_bench> ${CMAKE_CURRENT_SOURCE_DIR}/data/bunny.obj)
  set_tests_properties(StreamedPeakRssWithinEstimate PROPERTIES TIMEOUT 120)
endif()

# The include rules of docs/architecture.md (server never includes client/, gpu/ no gRPC, ...),
# on this tree and on copies that each break one rule.
add_test(NAME IncludeRules
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layout/include_rules_test.sh ${CMAKE_SOURCE_DIR})
