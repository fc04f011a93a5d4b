// grpc.health.v1.Health/Check for the server as a whole, spoken through gRPC's generic stub with
// hand-encoded messages (Debian's gRPC ships no generated health stubs): for `voxelize --health`,
// the container's HEALTHCHECK, and the tests. Kubernetes probes speak the same protocol.
#pragma once

#include <chrono>
#include <memory>

#include <grpcpp/channel.h>

#include "common/status.h"

namespace voxel::client {

enum class ServingStatus { kUnknown, kServing, kNotServing };

// The server's answer; the call's error (UNAVAILABLE when nobody listens, DEADLINE_EXCEEDED...)
// when there is none.
StatusOr<ServingStatus> CheckHealth(const std::shared_ptr<grpc::Channel>& channel,
                                    std::chrono::milliseconds deadline);

}  // namespace voxel::client
