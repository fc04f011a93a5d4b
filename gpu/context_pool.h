// A fixed set of worker threads, each owning one slice backend (for GL: one headless context)
// for its whole life, serving voxelization jobs from a shared FIFO queue.
//
// Why threads own contexts: a GL context is current on one thread, and moving it between
// threads costs a flush and invites driver bugs. So the backend is created, used and destroyed
// on its worker's thread, and callers never touch it; they lease it through a job instead.
//
// Lifecycle of a worker's backend:
//  - Built on the worker's own thread when the pool starts (CreateBackend or make_backend),
//    then warmed up (warm_up) before the worker takes a job or, the first time, Create returns.
//  - A job that returns UNAVAILABLE (the GL path's answer to GL_OUT_OF_MEMORY, an incomplete
//    framebuffer or a lost context) marks the context suspect: the worker destroys it and
//    builds a fresh one before it takes another job. The failed job still gets UNAVAILABLE;
//    the pool never retries a job (the caller knows whether retrying is worth it).
//  - A build that fails is retried with exponential backoff (10 ms .. 2 s) while the pool
//    lives; meanwhile that worker takes no jobs and the other workers carry on.
//  - When no worker has a backend, the pool fails fast: queued jobs and new submissions are
//    answered UNAVAILABLE with the last build error, until some worker builds one again.
//
// Thread safety: every public method may be called from any thread, concurrently, except the
// destructor (no call may race with it). A job's callback runs on a worker thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/grid.h"
#include "common/mesh.h"
#include "common/status.h"
#include "gpu/backend_factory.h"
#include "gpu/voxelizer.h"

namespace voxel::gpu {

using BackendMaker = std::function<StatusOr<std::unique_ptr<SliceBackend>>()>;

struct ContextPoolOptions {
  size_t workers = 1;      // threads, hence contexts; must be >= 1
  // What the workers pass to CreateBackend, each with its own device where egl_device is "all"
  // or a list (WorkerBackendOptions: worker i on the list's device i % n).
  BackendOptions backend;
  // When set, used instead of CreateBackend(backend), on the worker's thread, for every build
  // and rebuild: tests inject failing backends through it. Called concurrently from several
  // workers, so it must be thread-safe.
  BackendMaker make_backend;
  // When set, run on the worker's thread after each build and rebuild of its backend, before
  // the worker takes jobs (a first job that finds what later jobs find: server/worker_warmup.h).
  // UNAVAILABLE counts as a failed build; any other error is the warm-up's own to report, and
  // the worker serves. Called concurrently from several workers.
  std::function<Status(Voxelizer&)> warm_up;
};

class ContextPool {
 public:
  // Starts the workers and waits until each has tried to build its backend once.
  // INVALID_ARGUMENT when workers == 0, and WorkerBackendOptions' errors for a bad device list
  // (before any worker starts). UNAVAILABLE naming the errors when no worker could
  // build one; when only some failed, the pool starts and those keep retrying in the
  // background (Renderers() shows which).
  static StatusOr<std::unique_ptr<ContextPool>> Create(const ContextPoolOptions& options);

  // Stops accepting jobs and answers every job still queued CANCELLED ("pool shutting
  // down") without running it; jobs already running finish normally (a caller that wants them
  // cut short cancels their tokens first). Then joins the workers, each of which destroys its
  // backend on its own thread. Every future the pool handed out is ready when this returns.
  ~ContextPool();
  ContextPool(const ContextPool&) = delete;
  ContextPool& operator=(const ContextPool&) = delete;

  // Queues one voxelization. The pool keeps `mesh` and `token` alive until the job is done;
  // a null token means "never cancelled", a null mesh is INVALID_ARGUMENT. The token is
  // checked when a worker picks the job up (a cancelled or expired job is answered with the
  // token's status without running) and by the voxelizer between passes.
  std::future<StatusOr<VoxelizeResult>> Submit(std::shared_ptr<const Mesh> mesh, Grid grid,
                                               VoxelizeOptions options,
                                               std::shared_ptr<const CancelToken> token = nullptr);

  // The general lease: runs `fn` on a worker with that worker's Voxelizer (its backend's
  // context current on the calling thread) and answers fn's status. fn returns its results
  // through its own captures, must not keep the Voxelizer past its return, and should check
  // the token itself if it runs long. Returning UNAVAILABLE marks the context lost (see
  // above). Token handling before the run is as for Submit. An exception escaping fn is
  // answered INTERNAL rather than crossing the thread.
  std::future<Status> Lease(std::function<Status(Voxelizer&)> fn,
                            std::shared_ptr<const CancelToken> token = nullptr);

  size_t workers() const { return workers_.size(); }
  // Per worker: its backend's Name() ("gl: <renderer> [egl device N]" or "cpu"), or
  // "unavailable: <error>" while it has none.
  std::vector<std::string> Renderers() const;
  struct WorkerInfo {
    std::string renderer;  // as Renderers()
    uint64_t jobs = 0;     // jobs it has taken from the queue
  };
  std::vector<WorkerInfo> WorkerInfos() const;
  // Backends built after a worker's first attempt, i.e. replacements for a lost context or
  // for a failed first build.
  uint64_t rebuilds() const { return rebuilds_.load(std::memory_order_relaxed); }
  // Jobs waiting for a worker (not counting running ones).
  size_t queued() const;

 private:
  // A queued unit of work. Exactly one of run / reject is called, once, on some thread.
  struct Job {
    std::shared_ptr<const CancelToken> token;
    // On a worker: does the work, answers the caller, returns the work's status.
    std::function<Status(Voxelizer&)> run;
    // Answers the caller without running (cancelled, expired, shutting down, no backend).
    std::function<void(Status)> reject;
  };
  struct Worker {
    std::thread thread;
    BackendOptions backend;  // set before the thread starts; read by it only
    // All guarded by mutex_.
    std::string renderer;
    uint64_t jobs = 0;
    std::string error;     // its last build error, "" once a build succeeds
    bool started = false;  // first build attempted
    bool healthy = false;  // its last build succeeded (stays true while it rebuilds)
  };

  explicit ContextPool(const ContextPoolOptions& options);
  void Enqueue(Job job);
  void WorkerMain(size_t index);
  // Builds a backend on the calling thread and publishes the outcome; OK or the build error.
  Status Build(size_t index, std::unique_ptr<Voxelizer>* voxelizer, bool first);
  // Checks the token, then runs the job; returns its status (INTERNAL if it threw).
  static Status RunJob(Job& job, Voxelizer& voxelizer);

  const ContextPoolOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;     // jobs queued, or stopping
  std::condition_variable started_;  // a worker finished its first build attempt
  std::condition_variable stop_;     // stopping: cuts rebuild backoff short
  std::deque<Job> queue_;            // guarded by mutex_
  bool stopping_ = false;            // guarded by mutex_
  size_t healthy_ = 0;               // workers that have a backend; guarded by mutex_
  std::string last_error_;           // latest build error; guarded by mutex_
  std::vector<Worker> workers_;      // sized once in the constructor
  std::atomic<uint64_t> rebuilds_{0};
};

}  // namespace voxel::gpu
