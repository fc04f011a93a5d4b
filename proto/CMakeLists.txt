# The contract, compiled once into one library that the server and clients link.
find_package(Protobuf REQUIRED)
find_program(GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)

set(proto_src ${CMAKE_CURRENT_SOURCE_DIR}/voxelizer/v1/voxelizer.proto)
set(gen_dir ${CMAKE_BINARY_DIR}/generated)
set(gen_files
  ${gen_dir}/voxelizer/v1/voxelizer.pb.cc ${gen_dir}/voxelizer/v1/voxelizer.pb.h
  ${gen_dir}/voxelizer/v1/voxelizer.grpc.pb.cc ${gen_dir}/voxelizer/v1/voxelizer.grpc.pb.h)
add_custom_command(
  OUTPUT ${gen_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${gen_dir}
          --grpc_out=${gen_dir} --plugin=protoc-gen-grpc=${GRPC_CPP_PLUGIN} ${proto_src}
  DEPENDS ${proto_src}
  COMMENT "Generating C++ for voxelizer.proto")

add_library(voxel_proto STATIC ${gen_files})
target_include_directories(voxel_proto PUBLIC ${gen_dir})
target_link_libraries(voxel_proto PUBLIC gRPC::grpc++ protobuf::libprotobuf)
# Generated code is not ours to warn about.
target_compile_options(voxel_proto PRIVATE -w)
