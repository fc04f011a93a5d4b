// Finished calls counted by their gRPC status code, for ServerInfo.outcomes.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <string>

#include <grpcpp/support/status_code_enum.h>

namespace voxel::server {

// "OK", "RESOURCE_EXHAUSTED", ...: gRPC's names for its codes.
const char* GrpcCodeName(grpc::StatusCode code);

// Thread-safe; lock-free counting.
class OutcomeCounters {
 public:
  void Count(grpc::StatusCode code);
  // The codes counted at least once, by name.
  std::map<std::string, uint64_t> Snapshot() const;

 private:
  static constexpr int kCodes = 17;  // OK (0) .. UNAUTHENTICATED (16)
  std::array<std::atomic<uint64_t>, kCodes> counts_{};
};

}  // namespace voxel::server
