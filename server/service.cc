#include "server/service.h"

#include <cstdio>
#include <mutex>
#include <random>

#include "rpc/grpc_status.h"
#include "server/voxelize_call.h"

namespace voxel::server {

namespace v1 = ::voxelizer::v1;

std::string NewJobId() {
  static std::mutex mutex;
  static std::mt19937_64 engine{std::random_device{}()};
  uint64_t value;
  {
    std::lock_guard<std::mutex> lock(mutex);
    value = engine();
  }
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(value));
  return text;
}

namespace {

Status Authenticate(const BearerTokens* tokens, const grpc::CallbackServerContext& context) {
  if (tokens == nullptr) return Status::Ok();
  const auto& metadata = context.client_metadata();
  const auto found = metadata.find("authorization");
  if (found == metadata.end()) return tokens->Check(std::nullopt);
  return tokens->Check(std::string_view(found->second.data(), found->second.size()));
}

}  // namespace

VoxelizerService::VoxelizerService(const ServiceState& state, ServerIdentity identity)
    : state_(state), identity_(std::move(identity)) {}

grpc::ServerBidiReactor<v1::VoxelizeRequest, v1::VoxelizeResponse>* VoxelizerService::Voxelize(
    grpc::CallbackServerContext* context) {
  // Deletes itself in OnDone.
  return new VoxelizeCall(context, state_, NewJobId(), Authenticate(state_.tokens, *context));
}

grpc::ServerUnaryReactor* VoxelizerService::GetServerInfo(grpc::CallbackServerContext* context,
                                                          const v1::GetServerInfoRequest*,
                                                          v1::ServerInfo* info) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  if (Status auth = Authenticate(state_.tokens, *context); !auth.ok()) {
    state_.info_outcomes->Count(grpc::StatusCode::UNAUTHENTICATED);
    reactor->Finish(rpc::ToGrpcStatus(auth));
    return reactor;
  }
  info->set_version(identity_.version);
  for (const std::string& renderer : state_.pool->Renderers()) info->add_devices(renderer);
  info->set_workers(uint32_t(state_.pool->workers()));
  info->set_queue_depth(uint32_t(state_.queue->queued()));
  info->set_running(uint32_t(state_.queue->running()));
  info->set_queue_capacity(uint32_t(identity_.queue_capacity));
  v1::Limits* limits = info->mutable_limits();
  limits->set_max_upload_bytes(state_.max_upload_bytes);
  limits->set_max_resolution(state_.request_limits.max_resolution);
  limits->set_max_voxels(state_.request_limits.max_voxels);
  limits->set_max_triangles(state_.mesh_limits.max_triangles);
  limits->set_memory_budget_bytes(identity_.memory_budget_bytes);
  for (const auto& [code, count] : state_.outcomes->Snapshot())
    (*info->mutable_outcomes())[code] = count;
  info->set_uptime_s(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - state_.started).count());
  state_.info_outcomes->Count(grpc::StatusCode::OK);
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

}  // namespace voxel::server
