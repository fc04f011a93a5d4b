// The threads that decode uploaded meshes, so that gRPC's callback threads never do.
//
// gRPC's callback API runs every reaction on a small shared pool and requires reactions to be
// short: a reaction that decodes a 4.5-million-triangle Draco file for seconds stalls new
// connections and health checks for everyone. A finished upload is handed here instead; the
// queue is bounded, so a burst of uploads is refused (RESOURCE_EXHAUSTED with pushback) rather
// than piling up.
//
// Thread safety: Post may be called from any thread. Destruction runs what is queued, then joins.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace voxel::server {

class DecodeExecutor {
 public:
  DecodeExecutor(size_t threads, size_t max_queued);
  ~DecodeExecutor();
  DecodeExecutor(const DecodeExecutor&) = delete;
  DecodeExecutor& operator=(const DecodeExecutor&) = delete;

  // Queues `task` for a decode thread; false (and `task` is dropped) when `max_queued` tasks
  // already wait.
  bool Post(std::function<void()> task);
  size_t queued() const;

 private:
  void Run();

  const size_t max_queued_;
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> tasks_;  // guarded by mutex_
  bool stopping_ = false;                     // guarded by mutex_
  std::vector<std::thread> threads_;
};

}  // namespace voxel::server
