# libFuzzer targets (configure with clang and -DVOXEL_FUZZ=ON; scripts/fuzz.sh does it).
foreach(target mesh_decoding_fuzzer request_options_fuzzer rle_decoding_fuzzer)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE voxel_server)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
