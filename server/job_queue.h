// Admission: how many jobs the server takes on, and how much memory they may need together.
//
// The worker pool (gpu::ContextPool) queues without bound; this is the bound in front of it. A
// job is admitted when
//   queued + running < queue_capacity + workers   and   reserved + estimate <= memory_budget,
// otherwise Admit answers RESOURCE_EXHAUSTED at once (the client should back off), so a burst
// never turns into unbounded waiting or memory. A ticket walks queued -> running -> done:
// the slot is freed when the job leaves its worker, but the memory stays reserved until the
// ticket dies, because the reply may still be held while it streams to the client.
//
// Thread safety: all methods, and a ticket's, may be called from any thread. The JobQueue must
// outlive its tickets.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <utility>

#include "common/grid.h"
#include "common/mesh.h"
#include "gpu/job_memory.h"
#include "common/status.h"

namespace voxel::server {

struct AdmissionLimits {
  size_t queue_capacity = 16;
  size_t workers = 1;
  uint64_t memory_budget_bytes = uint64_t(8) << 30;
  // Of the budget, what the workers keep between jobs (gpu::Voxelizer::TrimKept's bound, for
  // all of them): set aside for good, jobs and uploads share the rest. At most the budget.
  uint64_t kept_bytes = 0;
};

// The memory a job is expected to need while admitted: what the engine holds at its peak
// (gpu/job_memory.h: O(surface) under the CPU sweep, a dozen bit volumes otherwise), the upload
// and the decoded mesh, and its reply buffer (at most `reply_buffer_bytes`, and never more than
// 4 bytes a voxel, a run per voxel).
uint64_t EstimateJobBytes(const Mesh& mesh, const Grid& grid, const gpu::VoxelizeOptions& options,
                          const gpu::EngineMemory& engine, uint64_t upload_bytes,
                          uint64_t reply_buffer_bytes);

class JobQueue {
 public:
  class Ticket {
   public:
    ~Ticket();
    Ticket(const Ticket&) = delete;
    Ticket& operator=(const Ticket&) = delete;
    // A worker picked the job up. No effect unless queued.
    void MarkRunning();
    // The job left its worker (with any outcome). Frees the slot; the memory stays reserved.
    void MarkDone();
    uint64_t bytes() const { return bytes_; }

   private:
    friend class JobQueue;
    enum class Phase { kQueued, kRunning, kDone };
    Ticket(JobQueue* queue, uint64_t bytes) : queue_(queue), bytes_(bytes) {}
    JobQueue* queue_;
    const uint64_t bytes_;
    Phase phase_ = Phase::kQueued;  // guarded by queue_->mutex_
  };

  // The bytes an upload buffers while it arrives, held in the same memory budget as the jobs,
  // so that many slow or stalled uploads cannot take the memory that admission promises to
  // jobs (or exhaust the host). Released on destruction or by Release(); move-only.
  class UploadHold {
   public:
    UploadHold() = default;
    UploadHold(UploadHold&& other) noexcept { *this = std::move(other); }
    UploadHold& operator=(UploadHold&& other) noexcept;
    ~UploadHold() { Release(); }
    // Grows the hold to `total` bytes. False, and nothing changes, when the budget has not that
    // much free now. A smaller `total` changes nothing.
    bool GrowTo(uint64_t total);
    void Release();
    uint64_t bytes() const { return bytes_; }

   private:
    friend class JobQueue;
    explicit UploadHold(JobQueue* queue) : queue_(queue) {}
    JobQueue* queue_ = nullptr;
    uint64_t bytes_ = 0;
  };

  explicit JobQueue(const AdmissionLimits& limits) : limits_(WithKeptInBudget(limits)) {}
  JobQueue(const JobQueue&) = delete;
  JobQueue& operator=(const JobQueue&) = delete;

  // A ticket (shared: the call and the job hold it), or RESOURCE_EXHAUSTED naming the limit.
  // `retry_later` (if given) tells a refusal that can succeed later (queue or budget full now)
  // from one that never can (the job alone is over the budget).
  StatusOr<std::shared_ptr<Ticket>> Admit(uint64_t estimated_bytes, bool* retry_later = nullptr);

  // An empty hold on this queue's budget, for one upload.
  UploadHold HoldForUpload() { return UploadHold(this); }

  size_t queued() const;
  size_t running() const;
  uint64_t reserved_bytes() const;
  const AdmissionLimits& limits() const { return limits_; }
  // What jobs and uploads share: the budget less what the workers keep.
  uint64_t job_budget_bytes() const { return limits_.memory_budget_bytes - limits_.kept_bytes; }

 private:
  static AdmissionLimits WithKeptInBudget(AdmissionLimits limits) {
    limits.kept_bytes = std::min(limits.kept_bytes, limits.memory_budget_bytes);
    return limits;
  }
  const AdmissionLimits limits_;
  mutable std::mutex mutex_;
  size_t queued_ = 0;        // guarded by mutex_
  size_t running_ = 0;       // guarded by mutex_
  uint64_t reserved_ = 0;    // guarded by mutex_
};

}  // namespace voxel::server
