#include "server/pool_job.h"

#include <atomic>
#include <chrono>
#include <new>
#include <optional>
#include <utility>

#include <spdlog/spdlog.h>

namespace voxel::server {
namespace {

using Clock = std::chrono::steady_clock;

// Shared by every copy of the pool's job function; the last copy dies with the pool's job.
class Completion {
 public:
  Completion(PoolJob job, PoolJobDone done)
      : job_(std::move(job)), done_(std::move(done)), submitted_(Clock::now()) {}
  Completion(const Completion&) = delete;
  Completion& operator=(const Completion&) = delete;

  ~Completion() {
    if (answered_.load()) return;
    Status why = job_.token->Check();
    if (why.ok())
      why = Unavailable(job_.calls && job_.calls->draining()
                            ? "server shutting down before the job could run; retry elsewhere"
                            : "no worker has a usable GPU context; retry later");
    Answer(std::move(why));
  }

  const PoolJob& job() const { return job_; }
  void Started() {
    job_.ticket->MarkRunning();
    queue_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - submitted_).count();
  }
  void Answer(StatusOr<gpu::VoxelizeStats> result) {
    if (answered_.exchange(true)) return;
    // The pool may hold this job for seconds more (a lost context is rebuilt before it lets
    // go): its share of the reservation and the mesh go now, so that a client retrying at once
    // finds the budget as free as the outcome implies. The call drops its own share as it
    // finishes.
    std::exchange(job_.ticket, nullptr)->MarkDone();
    job_.mesh.reset();
    done_(std::move(result), queue_ms_);
  }

 private:
  PoolJob job_;  // its ticket and mesh are released by Answer
  const PoolJobDone done_;
  const Clock::time_point submitted_;
  double queue_ms_ = 0.0;  // written by the worker before Answer, read in Answer
  std::atomic<bool> answered_{false};
};

}  // namespace

void RunOnPool(gpu::ContextPool& pool, PoolJob job, PoolJobDone done) {
  std::shared_ptr<const gpu::CancelToken> token = job.token;
  auto completion = std::make_shared<Completion>(std::move(job), std::move(done));
  auto work = [completion](gpu::Voxelizer& voxelizer) -> Status {
    const PoolJob& job = completion->job();
    completion->Started();
    if (job.started) job.started();
    spdlog::debug("job={} started on a worker ({})", job.job_id, voxelizer.backend().Name());
    std::optional<StatusOr<gpu::VoxelizeStats>> result;
    try {
      result.emplace(voxelizer.VoxelizeSlabs(*job.mesh, job.grid, job.options, *job.token,
                                            job.sink, job.start));
    } catch (const std::bad_alloc&) {
      result.emplace(ResourceExhausted("out of memory while voxelizing; use a coarser grid"));
    }
    // Returned to the pool too: UNAVAILABLE tells it the context is suspect.
    Status status = result->status();
    const uint64_t keep = job.worker_kept_bytes;
    completion->Answer(std::move(*result));
    // After the answer: freeing large buffers takes time the client need not wait for.
    voxelizer.TrimKept(keep);
    return status;
  };
  completion.reset();  // the pool's copy alone decides when an unrun job is answered
  (void)pool.Lease(std::move(work), std::move(token));
}

}  // namespace voxel::server
