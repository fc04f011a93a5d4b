// Clients for the standard services the server carries (health, reflection), spoken through
// gRPC's generic stub with hand-encoded messages: Debian's gRPC ships no generated stubs for
// them.
#pragma once

#include <future>
#include <string>
#include <vector>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "client/lib/health_check.h"

namespace voxel::server::testing {

inline std::string Flatten(const grpc::ByteBuffer& buffer) {
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (!buffer.Dump(&slices).ok()) return bytes;
  for (const grpc::Slice& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  return bytes;
}

inline grpc::ByteBuffer Buffer(const std::string& bytes) {
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}

enum class Health { kUnknown, kServing, kNotServing, kCallFailed };

inline Health CheckHealth(const std::shared_ptr<grpc::Channel>& channel) {
  StatusOr<client::ServingStatus> status = client::CheckHealth(channel, std::chrono::seconds(5));
  if (!status.ok()) return Health::kCallFailed;
  switch (status.value()) {
    case client::ServingStatus::kServing: return Health::kServing;
    case client::ServingStatus::kNotServing: return Health::kNotServing;
    case client::ServingStatus::kUnknown: return Health::kUnknown;
  }
  return Health::kUnknown;
}

// grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo with list_services (field 7,
// an empty string); returns the raw reply, in which each service name appears as a string.
inline std::string ListServicesReply(const std::shared_ptr<grpc::Channel>& channel) {
  grpc::GenericStub stub(channel);
  grpc::CompletionQueue cq;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  auto call = stub.PrepareCall(
      &context, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  auto step = [&](auto start) {
    void* tag = nullptr;
    bool ok = false;
    start();
    return cq.Next(&tag, &ok) && ok;
  };
  std::string reply;
  grpc::ByteBuffer request = Buffer(std::string("\x3a\x00", 2)), response;
  if (step([&] { call->StartCall(reinterpret_cast<void*>(1)); }) &&
      step([&] { call->Write(request, reinterpret_cast<void*>(2)); }) &&
      step([&] { call->Read(&response, reinterpret_cast<void*>(3)); }))
    reply = Flatten(response);
  context.TryCancel();
  grpc::Status status;
  step([&] { call->Finish(&status, reinterpret_cast<void*>(4)); });
  cq.Shutdown();
  void* tag;
  bool ok;
  while (cq.Next(&tag, &ok)) {
  }
  return reply;
}

}  // namespace voxel::server::testing
