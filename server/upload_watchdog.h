// Ends uploads whose client stops sending. A Voxelize call buffers its upload until the client
// half-closes; a client that opens a stream, sends part of a mesh and then goes quiet would hold
// its buffer, its memory hold and a stream forever. While a call uploads, it holds a Watch; a
// call whose client has sent nothing for the idle timeout is cancelled (TryCancel: the client
// sees CANCELLED, the server logs and counts why).
//
// Thread safety: every method may be called from any thread. The watchdog must outlive every
// Watch it handed out and the contexts they point to are only used until Stop() returns.
#pragma once

#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <grpcpp/server_context.h>

namespace voxel::server {

class UploadWatchdog {
 public:
  class Watch {
   public:
    // A message arrived: the idle time starts again.
    void Touch();
    // The upload is over (or the call finishes): after this returns the watchdog never touches
    // the context again. Idempotent.
    void Stop();
    // Whether the watchdog cancelled the call for being idle.
    bool expired() const;

   private:
    friend class UploadWatchdog;
    using Clock = std::chrono::steady_clock;
    explicit Watch(grpc::CallbackServerContext* context)
        : context_(context), last_(Clock::now()) {}
    // Cancels the call if it has been idle longer than `idle`; false once the watch is over.
    bool CancelIfIdle(Clock::time_point now, std::chrono::milliseconds idle);

    mutable std::mutex mutex_;
    std::condition_variable cancelled_;
    grpc::CallbackServerContext* context_;  // guarded by mutex_; null once stopped
    Clock::time_point last_;                // guarded by mutex_
    bool expired_ = false;                  // guarded by mutex_
    // While TryCancel runs (without mutex_: gRPC may run the call's reactions inline in it,
    // and they call Stop), the thread running it; Stop from elsewhere waits for it to return.
    std::thread::id cancelling_;            // guarded by mutex_
  };

  explicit UploadWatchdog(std::chrono::milliseconds idle_timeout);
  ~UploadWatchdog();
  UploadWatchdog(const UploadWatchdog&) = delete;
  UploadWatchdog& operator=(const UploadWatchdog&) = delete;

  // Starts watching the upload of the call with `context`.
  std::shared_ptr<Watch> Start(grpc::CallbackServerContext* context);
  std::chrono::milliseconds idle_timeout() const { return idle_timeout_; }

 private:
  void Run();

  const std::chrono::milliseconds idle_timeout_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<std::shared_ptr<Watch>> watches_;  // guarded by mutex_
  bool stopping_ = false;                        // guarded by mutex_
  std::thread thread_;
};

}  // namespace voxel::server
