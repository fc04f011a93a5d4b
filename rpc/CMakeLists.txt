# What both ends of the wire share beyond the proto: the one gRPC <-> voxel status mapping, and
# the proto's bounds as a Box3.
add_library(voxel_rpc STATIC grpc_status.cc wire_bounds.cc)
target_link_libraries(voxel_rpc PUBLIC voxel_common voxel_proto gRPC::grpc++)
