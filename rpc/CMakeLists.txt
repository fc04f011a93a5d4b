# What both ends of the wire share beyond the proto: the one gRPC <-> voxel status mapping.
add_library(voxel_rpc STATIC grpc_status.cc)
target_link_libraries(voxel_rpc PUBLIC voxel_common gRPC::grpc++)
