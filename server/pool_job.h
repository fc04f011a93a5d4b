// Runs one admitted job on the worker pool and reports its outcome exactly once, on whichever
// thread it is known, without anyone blocking on a future.
//
// The pool either runs the job's function on a worker (which voxelizes and reports) or drops
// it unrun: a cancelled or expired token, the pool shutting down, no worker with a context.
// Then it answers only the future that Lease returns, which nobody waits on; instead the job's
// state reports from its destructor when the pool lets go of the job, with the token's reason,
// or UNAVAILABLE.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "common/grid.h"
#include "common/mesh.h"
#include "common/status.h"
#include "gpu/context_pool.h"
#include "gpu/voxelizer.h"
#include "server/call_registry.h"
#include "server/job_queue.h"

namespace voxel::server {

// The outcome and the milliseconds the job waited for a worker. Called on a worker thread, or
// on the submitting thread when the pool refuses the job at once (so the submitter must not
// touch anything `done` may free once RunOnPool is called).
using PoolJobDone = std::function<void(StatusOr<gpu::VoxelizeStats> stats, double queue_ms)>;

struct PoolJob {
  std::string job_id;  // for the log
  std::shared_ptr<const Mesh> mesh;
  Grid grid;
  gpu::VoxelizeOptions options;
  std::shared_ptr<const gpu::CancelToken> token;  // never null
  std::shared_ptr<JobQueue::Ticket> ticket;       // marked running and done here; never null
  const CallRegistry* calls = nullptr;            // says whether a refusal means draining
  // On the worker as it takes the job, before voxelizing; may be null.
  std::function<void()> started;
  // The volume goes to these on the worker, slab by slab (gpu::Voxelizer::VoxelizeSlabs).
  gpu::SlabStart start;
  gpu::SlabSink sink;  // never null
  // After the job the worker keeps at most this for the next one (counted in the budget).
  uint64_t worker_kept_bytes = 0;
};

// A job whose backend fails UNAVAILABLE makes the pool rebuild that worker's context; the job
// reports UNAVAILABLE. std::bad_alloc while voxelizing reports RESOURCE_EXHAUSTED.
// `done` comes after the last slab reached the sink.
void RunOnPool(gpu::ContextPool& pool, PoolJob job, PoolJobDone done);

}  // namespace voxel::server
