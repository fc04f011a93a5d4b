// The one mapping between gRPC's status and ours, both ways; the server reuses ToGrpcStatus.
// Lives outside common/ because common/ never includes gRPC.
#pragma once

#include <grpcpp/support/status.h>

#include "common/status.h"

namespace voxel::rpc {

// Our codes share gRPC's numbers, so this is one to one; the message is kept as it is.
grpc::Status ToGrpcStatus(const Status& status);

// gRPC codes we have no equivalent for map to the one that says what the caller should do,
// with the gRPC code name prefixed to the message so that nothing is lost:
// ABORTED -> UNAVAILABLE (retry); OUT_OF_RANGE -> INVALID_ARGUMENT; ALREADY_EXISTS,
// PERMISSION_DENIED, UNIMPLEMENTED -> FAILED_PRECONDITION (fix the setup);
// UNKNOWN, DATA_LOSS and anything else -> INTERNAL.
Status FromGrpcStatus(const grpc::Status& status);

}  // namespace voxel::rpc
