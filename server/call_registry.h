// The Voxelize calls alive right now, for draining: refuse new calls, wait until the live ones
// end, or cancel them all when the drain timeout passes.
//
// Thread safety: every method may be called from any thread. The registry must outlive every
// Registration it handed out.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include "gpu/voxelizer.h"

namespace voxel::server {

class CallRegistry {
 public:
  // Unregisters on destruction (move-only).
  class Registration {
   public:
    Registration() = default;
    Registration(Registration&& other) noexcept { *this = std::move(other); }
    Registration& operator=(Registration&& other) noexcept;
    ~Registration();

   private:
    friend class CallRegistry;
    Registration(CallRegistry* registry, uint64_t id) : registry_(registry), id_(id) {}
    CallRegistry* registry_ = nullptr;
    uint64_t id_ = 0;
  };

  // Registers a call whose work `token` cancels. Returns an empty Registration (and registers
  // nothing) once draining has started: the caller should answer UNAVAILABLE.
  Registration Register(std::shared_ptr<gpu::CancelToken> token, bool* accepted);

  void StartDraining();
  bool draining() const;
  size_t active() const;
  // True when no call is registered before `deadline`.
  bool WaitIdle(std::chrono::steady_clock::time_point deadline);
  // Cancels the token of every registered call.
  void CancelAll();

 private:
  void Unregister(uint64_t id);

  mutable std::mutex mutex_;
  std::condition_variable idle_;
  std::map<uint64_t, std::shared_ptr<gpu::CancelToken>> calls_;  // guarded by mutex_
  uint64_t next_id_ = 1;                                           // guarded by mutex_
  bool draining_ = false;                                          // guarded by mutex_
};

}  // namespace voxel::server
