#include "rpc/grpc_status.h"

#include <gtest/gtest.h>

namespace voxel::client {
namespace {

TEST(GrpcStatusTest, EveryVoxelCodeRoundTripsWithItsMessage) {
  for (StatusCode code :
       {StatusCode::kCancelled, StatusCode::kInvalidArgument, StatusCode::kDeadlineExceeded,
        StatusCode::kNotFound, StatusCode::kResourceExhausted, StatusCode::kFailedPrecondition,
        StatusCode::kInternal, StatusCode::kUnavailable, StatusCode::kUnauthenticated}) {
    const grpc::Status g = rpc::ToGrpcStatus(Status(code, "field x: bad"));
    EXPECT_EQ(int(g.error_code()), int(code)) << StatusCodeName(code);
    EXPECT_EQ(g.error_message(), "field x: bad");
    const Status back = rpc::FromGrpcStatus(g);
    EXPECT_EQ(back.code(), code);
    EXPECT_EQ(back.message(), "field x: bad");
  }
  EXPECT_TRUE(rpc::ToGrpcStatus(Status::Ok()).ok());
  EXPECT_TRUE(rpc::FromGrpcStatus(grpc::Status::OK).ok());
}

TEST(GrpcStatusTest, CodesWithoutAnEquivalentSayWhatToDoAndKeepTheirName) {
  struct Case {
    grpc::StatusCode grpc;
    StatusCode ours;
    const char* prefix;
  };
  const Case cases[] = {
      {grpc::StatusCode::ABORTED, StatusCode::kUnavailable, "ABORTED: "},
      {grpc::StatusCode::OUT_OF_RANGE, StatusCode::kInvalidArgument, "OUT_OF_RANGE: "},
      {grpc::StatusCode::ALREADY_EXISTS, StatusCode::kFailedPrecondition, "ALREADY_EXISTS: "},
      {grpc::StatusCode::PERMISSION_DENIED, StatusCode::kFailedPrecondition,
       "PERMISSION_DENIED: "},
      {grpc::StatusCode::UNIMPLEMENTED, StatusCode::kFailedPrecondition, "UNIMPLEMENTED: "},
      {grpc::StatusCode::UNKNOWN, StatusCode::kInternal, "UNKNOWN: "},
      {grpc::StatusCode::DATA_LOSS, StatusCode::kInternal, "DATA_LOSS: "},
  };
  for (const Case& c : cases) {
    const Status s = rpc::FromGrpcStatus(grpc::Status(c.grpc, "why"));
    EXPECT_EQ(s.code(), c.ours) << c.prefix;
    EXPECT_EQ(s.message(), std::string(c.prefix) + "why");
  }
}

}  // namespace
}  // namespace voxel::client
