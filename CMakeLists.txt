cmake_minimum_required(VERSION 3.20)
project(voxelizer VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# OFF, ON (AddressSanitizer + UndefinedBehaviorSanitizer) or thread (ThreadSanitizer).
set(VOXEL_SANITIZE OFF CACHE STRING "Sanitizers: OFF, ON (address+undefined) or thread")
set_property(CACHE VOXEL_SANITIZE PROPERTY STRINGS OFF ON thread)
option(VOXEL_BUILD_TESTS "Build the tests" ON)
# libFuzzer targets in tests/fuzz (clang only): everything is compiled with the fuzzer's
# coverage instrumentation plus ASan and UBSan. scripts/fuzz.sh configures and runs them.
option(VOXEL_FUZZ "Build the libFuzzer targets (clang)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

add_compile_options(-Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
set(VOXEL_ASAN OFF)  # tests/CMakeLists.txt adds a leak-check helper to ASan builds
if(VOXEL_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(VOXEL_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
elseif(VOXEL_SANITIZE)
  set(VOXEL_ASAN ON)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
find_package(glm REQUIRED)
find_package(draco REQUIRED)
find_package(assimp REQUIRED)  # Debian's libassimp-dev config: target assimp::assimp
find_package(gRPC REQUIRED)
find_package(OpenSSL REQUIRED)  # gRPC's own TLS library: the server checks its key pair with it
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)        # flags of the three programs (libcli11-dev)
find_package(nlohmann_json CONFIG REQUIRED)  # every JSON the programs write (nlohmann-json3-dev)
# .vdb output (libopenvdb-dev). Its FindOpenVDB.cmake insists on Boost.Iostreams, which only
# the library itself uses (delayed loading), so the target is made here from the library, its
# headers and the two libraries its headers call inline: TBB and Imath (half floats). Imath's
# own CMake config is not used: it warns about its Python bindings, which are not installed.
# The headers also include Boost's (libboost-dev).
find_path(OPENVDB_INCLUDE_DIR openvdb/openvdb.h REQUIRED)
find_library(OPENVDB_LIBRARY openvdb REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_library(IMATH_LIBRARY NAMES Imath-3_1 Imath REQUIRED)
add_library(OpenVDB::openvdb INTERFACE IMPORTED)
target_include_directories(OpenVDB::openvdb INTERFACE ${OPENVDB_INCLUDE_DIR})
target_link_libraries(OpenVDB::openvdb INTERFACE ${OPENVDB_LIBRARY} TBB::tbb ${IMATH_LIBRARY})
# .npz output (libzip-dev). Through pkg-config: Debian's libzip CMake config also requires the
# zipcmp/zipmerge programs, which live in another package.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(ISAL REQUIRED IMPORTED_TARGET libisal)  # the wire checksum (common/rle.cc)

include_directories(${CMAKE_SOURCE_DIR})

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(io)
add_subdirectory(rpc)
add_subdirectory(gpu)
add_subdirectory(client)
add_subdirectory(server)
add_subdirectory(bench)
if(VOXEL_FUZZ)
  add_subdirectory(tests/fuzz)
elseif(VOXEL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(python)
