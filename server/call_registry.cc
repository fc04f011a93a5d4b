#include "server/call_registry.h"

#include <utility>

namespace voxel::server {

CallRegistry::Registration& CallRegistry::Registration::operator=(Registration&& other) noexcept {
  if (this != &other) {
    if (registry_) registry_->Unregister(id_);
    registry_ = std::exchange(other.registry_, nullptr);
    id_ = other.id_;
  }
  return *this;
}

CallRegistry::Registration::~Registration() {
  if (registry_) registry_->Unregister(id_);
}

CallRegistry::Registration CallRegistry::Register(std::shared_ptr<gpu::CancelToken> token,
                                                  bool* accepted) {
  std::lock_guard<std::mutex> lock(mutex_);
  *accepted = !draining_;
  if (draining_) return Registration();
  const uint64_t id = next_id_++;
  calls_.emplace(id, std::move(token));
  return Registration(this, id);
}

void CallRegistry::Unregister(uint64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  calls_.erase(id);
  if (calls_.empty()) idle_.notify_all();
}

void CallRegistry::StartDraining() {
  std::lock_guard<std::mutex> lock(mutex_);
  draining_ = true;
}

bool CallRegistry::draining() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return draining_;
}

size_t CallRegistry::active() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return calls_.size();
}

bool CallRegistry::WaitIdle(std::chrono::steady_clock::time_point deadline) {
  std::unique_lock<std::mutex> lock(mutex_);
  return idle_.wait_until(lock, deadline, [this] { return calls_.empty(); });
}

void CallRegistry::CancelAll() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& [id, token] : calls_) token->Cancel();
}

}  // namespace voxel::server
