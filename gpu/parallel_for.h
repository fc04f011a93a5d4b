// Splits [0, n) into contiguous chunks run at once on the calling thread and helper threads.
//
// The helpers are kept per calling thread (a server worker, the CLI's main thread) and reused by
// every later call from it: a small job makes about ten parallel loops, and starting their
// threads anew each time was a tenth of such a job (docs/benchmarks.md).
//
// A helper woken onto the caller's CPU moves off it: Linux places a wakee beside its waker when
// no CPU looks idle at that instant (in a server, the client or a gRPC thread was still running
// on the other one), and then keeps both there while they are cache-hot, so a two-thread loop
// ran on one core for up to 50 ms (docs/benchmarks.md, "A fresh server's first job").
#pragma once

#include <algorithm>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace voxel::gpu {

// The CPU the calling thread runs on, or -1 where that cannot be asked.
int CurrentCpu();
// When the calling thread runs on `cpu` and may run elsewhere, moves it to one of its other
// allowed CPUs, then allows `cpu` again (the scheduler may bring it back later, as it would any
// thread). Costs two sched_setaffinity calls; does nothing when `cpu` is not the current one.
void LeaveCpu(int cpu);

// Helper threads of one calling thread. Run(count, task) calls task(0) on the caller and
// task(1) ... task(count - 1) each on its own helper, all at once (tasks may wait on each
// other), and returns when all have returned. A task may itself call ParallelForChunks: a
// helper has helpers of its own, and a call from task(0) gets a pool of its own for the call.
class ChunkPool {
 public:
  ChunkPool() = default;
  ChunkPool(const ChunkPool&) = delete;
  ChunkPool& operator=(const ChunkPool&) = delete;
  ~ChunkPool() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    work_.notify_all();
    for (std::thread& t : threads_) t.join();
  }

  // The calling thread's pool.
  static ChunkPool& ForThisThread() {
    thread_local ChunkPool pool;
    return pool;
  }

  void Run(size_t count, const std::function<void(size_t)>& task) {
    if (busy_) {  // called again from task(0): this pool's helpers are taken
      ChunkPool nested;
      nested.Run(count, task);
      return;
    }
    Grow(count - 1);  // throws std::system_error, as std::thread does, when none can be had
    busy_ = true;
    RunStarted(count, task);
    busy_ = false;
  }

 private:
  // Noexcept: a task that throws ends the process, as it did on a std::thread, rather than
  // unwinding while helpers still run it.
  void RunStarted(size_t count, const std::function<void(size_t)>& task) noexcept {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      task_ = &task;
      caller_cpu_ = CurrentCpu();
      count_ = count;
      pending_ = count - 1;
      ++generation_;
    }
    work_.notify_all();
    task(0);
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    task_ = nullptr;
  }

  void Grow(size_t wanted) {
    while (threads_.size() < wanted) {
      const size_t index = threads_.size() + 1;
      threads_.emplace_back([this, index] { HelperMain(index); });
    }
  }

  void HelperMain(size_t index) {
    uint64_t seen = 0;
    for (;;) {
      const std::function<void(size_t)>* task;
      int caller_cpu;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        work_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
        if (index >= count_) continue;
        task = task_;
        caller_cpu = caller_cpu_;
      }
      LeaveCpu(caller_cpu);
      (*task)(index);
      bool last;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        last = --pending_ == 0;
      }
      if (last) done_.notify_one();
    }
  }

  std::mutex mutex_;
  std::condition_variable work_, done_;
  std::vector<std::thread> threads_;
  const std::function<void(size_t)>* task_ = nullptr;
  int caller_cpu_ = -1;  // where the caller ran when it started the tasks
  size_t count_ = 0, pending_ = 0;
  uint64_t generation_ = 0;
  bool stop_ = false;
  bool busy_ = false;  // in Run; only the owning thread reads or writes it
};

// fn(chunk, begin, end) for at most `threads` chunks of at least `min_chunk` items (fewer
// chunks when n is small); chunk < threads, so callers can size per-chunk outputs by threads.
// The chunks run at once, so a chunk may wait for another's progress.
template <typename Fn>
void ParallelForChunks(size_t n, unsigned threads, size_t min_chunk, Fn&& fn) {
  const size_t chunks =
      std::max<size_t>(1, std::min<size_t>(threads, n / std::max<size_t>(1, min_chunk)));
  if (chunks == 1) {
    fn(size_t(0), size_t(0), n);
    return;
  }
  const size_t size = (n + chunks - 1) / chunks;
  const size_t used = (n + size - 1) / size;  // the last chunks may be empty
  ChunkPool::ForThisThread().Run(used, [&fn, size, n](size_t c) {
    const size_t b = c * size, e = std::min(n, b + size);
    fn(c, b, e);
  });
}

// fn(begin, end) over chunks of about n / threads (one thread when n < 64).
template <typename Fn>
void ParallelFor(size_t n, unsigned threads, Fn&& fn) {
  const unsigned workers = unsigned(std::max<size_t>(1, std::min<size_t>(threads, n / 64 + 1)));
  ParallelForChunks(n, workers, 1, [&fn](size_t, size_t b, size_t e) { fn(b, e); });
}

}  // namespace voxel::gpu
