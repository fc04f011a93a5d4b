#include "rpc/grpc_status.h"

#include <string>

namespace voxel::rpc {

grpc::Status ToGrpcStatus(const Status& status) {
  switch (status.code()) {
    case StatusCode::kOk: return grpc::Status::OK;
    case StatusCode::kCancelled: return {grpc::StatusCode::CANCELLED, status.message()};
    case StatusCode::kInvalidArgument:
      return {grpc::StatusCode::INVALID_ARGUMENT, status.message()};
    case StatusCode::kDeadlineExceeded:
      return {grpc::StatusCode::DEADLINE_EXCEEDED, status.message()};
    case StatusCode::kNotFound: return {grpc::StatusCode::NOT_FOUND, status.message()};
    case StatusCode::kResourceExhausted:
      return {grpc::StatusCode::RESOURCE_EXHAUSTED, status.message()};
    case StatusCode::kFailedPrecondition:
      return {grpc::StatusCode::FAILED_PRECONDITION, status.message()};
    case StatusCode::kInternal: return {grpc::StatusCode::INTERNAL, status.message()};
    case StatusCode::kUnavailable: return {grpc::StatusCode::UNAVAILABLE, status.message()};
    case StatusCode::kUnauthenticated:
      return {grpc::StatusCode::UNAUTHENTICATED, status.message()};
  }
  return {grpc::StatusCode::INTERNAL, "unmapped status code " +
                                          std::to_string(int(status.code())) + ": " +
                                          status.message()};
}

Status FromGrpcStatus(const grpc::Status& status) {
  const std::string& m = status.error_message();
  switch (status.error_code()) {
    case grpc::StatusCode::OK: return Status::Ok();
    case grpc::StatusCode::CANCELLED: return {StatusCode::kCancelled, m};
    case grpc::StatusCode::INVALID_ARGUMENT: return {StatusCode::kInvalidArgument, m};
    case grpc::StatusCode::DEADLINE_EXCEEDED: return {StatusCode::kDeadlineExceeded, m};
    case grpc::StatusCode::NOT_FOUND: return {StatusCode::kNotFound, m};
    case grpc::StatusCode::RESOURCE_EXHAUSTED: return {StatusCode::kResourceExhausted, m};
    case grpc::StatusCode::FAILED_PRECONDITION: return {StatusCode::kFailedPrecondition, m};
    case grpc::StatusCode::INTERNAL: return {StatusCode::kInternal, m};
    case grpc::StatusCode::UNAVAILABLE: return {StatusCode::kUnavailable, m};
    case grpc::StatusCode::ABORTED: return {StatusCode::kUnavailable, "ABORTED: " + m};
    case grpc::StatusCode::OUT_OF_RANGE: return {StatusCode::kInvalidArgument, "OUT_OF_RANGE: " + m};
    case grpc::StatusCode::ALREADY_EXISTS:
      return {StatusCode::kFailedPrecondition, "ALREADY_EXISTS: " + m};
    case grpc::StatusCode::PERMISSION_DENIED:
      return {StatusCode::kFailedPrecondition, "PERMISSION_DENIED: " + m};
    case grpc::StatusCode::UNAUTHENTICATED: return {StatusCode::kUnauthenticated, m};
    case grpc::StatusCode::UNIMPLEMENTED:
      return {StatusCode::kFailedPrecondition, "UNIMPLEMENTED: " + m};
    case grpc::StatusCode::UNKNOWN: return {StatusCode::kInternal, "UNKNOWN: " + m};
    case grpc::StatusCode::DATA_LOSS: return {StatusCode::kInternal, "DATA_LOSS: " + m};
    default: break;
  }
  return {StatusCode::kInternal,
          "gRPC status " + std::to_string(int(status.error_code())) + ": " + m};
}

}  // namespace voxel::rpc
