#include "server/job_queue.h"

#include <algorithm>

#include "server/mesh_decoding.h"

#include <string>

#include "gpu/voxelizer.h"

namespace voxel::server {

uint64_t EstimateJobBytes(const Mesh& mesh, const Grid& grid, const gpu::VoxelizeOptions& options,
                          const gpu::EngineMemory& engine, uint64_t upload_bytes,
                          uint64_t reply_buffer_bytes) {
  const uint64_t mesh_bytes = MeshBytes(mesh);
  const uint64_t reply = std::min(reply_buffer_bytes, grid.VoxelCount() * 4 + 64);
  return gpu::EstimateEngineBytes(mesh, grid, options, engine) + upload_bytes + mesh_bytes + reply;
}

JobQueue::Ticket::~Ticket() {
  std::lock_guard<std::mutex> lock(queue_->mutex_);
  if (phase_ == Phase::kQueued) --queue_->queued_;
  if (phase_ == Phase::kRunning) --queue_->running_;
  queue_->reserved_ -= bytes_;
}

void JobQueue::Ticket::MarkRunning() {
  std::lock_guard<std::mutex> lock(queue_->mutex_);
  if (phase_ != Phase::kQueued) return;
  --queue_->queued_;
  ++queue_->running_;
  phase_ = Phase::kRunning;
}

void JobQueue::Ticket::MarkDone() {
  std::lock_guard<std::mutex> lock(queue_->mutex_);
  if (phase_ == Phase::kQueued) --queue_->queued_;
  if (phase_ == Phase::kRunning) --queue_->running_;
  phase_ = Phase::kDone;
}

StatusOr<std::shared_ptr<JobQueue::Ticket>> JobQueue::Admit(uint64_t estimated_bytes,
                                                           bool* retry_later) {
  std::lock_guard<std::mutex> lock(mutex_);
  const size_t capacity = limits_.queue_capacity + limits_.workers;
  const uint64_t budget = job_budget_bytes();
  const bool over_budget = estimated_bytes > budget;
  if (retry_later != nullptr) *retry_later = !over_budget;
  if (queued_ + running_ >= capacity)
    return ResourceExhausted("queue full: " + std::to_string(queued_) + " queued and " +
                             std::to_string(running_) + " running jobs (capacity " +
                             std::to_string(capacity) + "); retry later");
  if (over_budget)
    return ResourceExhausted("memory budget: the job needs about " +
                             std::to_string(estimated_bytes >> 20) +
                             " MiB, more than the server's memory_budget_bytes (" +
                             std::to_string(limits_.memory_budget_bytes >> 20) + " MiB, " +
                             std::to_string(limits_.kept_bytes >> 20) +
                             " MiB of it kept by the workers between jobs); use a coarser grid");
  if (estimated_bytes > budget - reserved_)
    return ResourceExhausted("memory budget: the job needs about " +
                             std::to_string(estimated_bytes >> 20) + " MiB and only " +
                             std::to_string((budget - reserved_) >> 20) +
                             " MiB are free now; retry later");
  ++queued_;
  reserved_ += estimated_bytes;
  return std::shared_ptr<Ticket>(new Ticket(this, estimated_bytes));
}

JobQueue::UploadHold& JobQueue::UploadHold::operator=(UploadHold&& other) noexcept {
  if (this != &other) {
    Release();
    queue_ = std::exchange(other.queue_, nullptr);
    bytes_ = std::exchange(other.bytes_, 0);
  }
  return *this;
}

bool JobQueue::UploadHold::GrowTo(uint64_t total) {
  if (queue_ == nullptr) return false;
  if (total <= bytes_) return true;
  std::lock_guard<std::mutex> lock(queue_->mutex_);
  const uint64_t more = total - bytes_;
  if (more > queue_->job_budget_bytes() - queue_->reserved_) return false;
  queue_->reserved_ += more;
  bytes_ = total;
  return true;
}

void JobQueue::UploadHold::Release() {
  if (queue_ == nullptr || bytes_ == 0) return;
  std::lock_guard<std::mutex> lock(queue_->mutex_);
  queue_->reserved_ -= std::exchange(bytes_, 0);
}

size_t JobQueue::queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queued_;
}

size_t JobQueue::running() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return running_;
}

uint64_t JobQueue::reserved_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return reserved_;
}

}  // namespace voxel::server
