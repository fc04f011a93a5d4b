// The voxelizer.v1.Voxelizer service on gRPC's callback API: one VoxelizeCall reactor per
// Voxelize call, and GetServerInfo answered inline from the shared state.
#pragma once

#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "server/service_state.h"
#include "voxelizer/v1/voxelizer.grpc.pb.h"

namespace voxel::server {

// What GetServerInfo reports besides the live counters; fixed when the server starts.
struct ServerIdentity {
  std::string version;
  size_t queue_capacity = 0;
  uint64_t memory_budget_bytes = 0;
};

class VoxelizerService final : public voxelizer::v1::Voxelizer::CallbackService {
 public:
  // `state`'s pointers must outlive every call (see service_state.h).
  VoxelizerService(const ServiceState& state, ServerIdentity identity);

  grpc::ServerBidiReactor<voxelizer::v1::VoxelizeRequest, voxelizer::v1::VoxelizeResponse>*
  Voxelize(grpc::CallbackServerContext* context) override;

  grpc::ServerUnaryReactor* GetServerInfo(grpc::CallbackServerContext* context,
                                          const voxelizer::v1::GetServerInfoRequest* request,
                                          voxelizer::v1::ServerInfo* response) override;

 private:
  const ServiceState state_;
  const ServerIdentity identity_;
};

// A fresh job id: 16 hex digits, random, so that ids from replicas do not collide in a shared
// log. Thread-safe.
std::string NewJobId();

}  // namespace voxel::server
