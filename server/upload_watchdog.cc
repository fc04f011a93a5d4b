#include "server/upload_watchdog.h"

#include <algorithm>
#include <utility>

namespace voxel::server {

void UploadWatchdog::Watch::Touch() {
  std::lock_guard<std::mutex> lock(mutex_);
  last_ = Clock::now();
}

void UploadWatchdog::Watch::Stop() {
  std::unique_lock<std::mutex> lock(mutex_);
  // From a reaction that TryCancel runs inline, the context is still alive: nothing to wait for.
  if (cancelling_ != std::this_thread::get_id())
    cancelled_.wait(lock, [this] { return cancelling_ == std::thread::id(); });
  context_ = nullptr;
}

bool UploadWatchdog::Watch::expired() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return expired_;
}

bool UploadWatchdog::Watch::CancelIfIdle(Clock::time_point now, std::chrono::milliseconds idle) {
  grpc::CallbackServerContext* context;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (context_ == nullptr) return false;
    if (now - last_ < idle) return true;
    expired_ = true;
    context = std::exchange(context_, nullptr);
    cancelling_ = std::this_thread::get_id();
  }
  // The call cannot end meanwhile: its Stop (before it finishes) waits for this.
  context->TryCancel();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    cancelling_ = std::thread::id();
  }
  cancelled_.notify_all();
  return false;
}

UploadWatchdog::UploadWatchdog(std::chrono::milliseconds idle_timeout)
    : idle_timeout_(idle_timeout), thread_([this] { Run(); }) {}

UploadWatchdog::~UploadWatchdog() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

std::shared_ptr<UploadWatchdog::Watch> UploadWatchdog::Start(grpc::CallbackServerContext* context) {
  std::shared_ptr<Watch> watch(new Watch(context));
  std::lock_guard<std::mutex> lock(mutex_);
  watches_.push_back(watch);
  return watch;
}

void UploadWatchdog::Run() {
  // A quarter of the timeout between scans: a stalled upload ends within 1.25 timeouts.
  const auto period = std::clamp<std::chrono::milliseconds>(
      idle_timeout_ / 4, std::chrono::milliseconds(10), std::chrono::milliseconds(1000));
  std::unique_lock<std::mutex> lock(mutex_);
  while (!wake_.wait_for(lock, period, [this] { return stopping_; })) {
    // Scanned without the lock: cancelling can run reactions inline, and new calls Start.
    const std::vector<std::shared_ptr<Watch>> watches = watches_;
    lock.unlock();
    std::vector<const Watch*> over;
    const auto now = std::chrono::steady_clock::now();
    for (const std::shared_ptr<Watch>& watch : watches)
      if (!watch->CancelIfIdle(now, idle_timeout_)) over.push_back(watch.get());
    lock.lock();
    std::erase_if(watches_, [&](const std::shared_ptr<Watch>& watch) {
      return std::find(over.begin(), over.end(), watch.get()) != over.end();
    });
  }
}

}  // namespace voxel::server
