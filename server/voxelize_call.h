// One Voxelize call, as a gRPC callback reactor: read options and mesh chunks, validate and
// decode on half-close, admit, run on a pool worker, and stream header, runs..., summary as the
// worker makes them (slab_stream.h).
//
// Lifetime: created by the service on a gRPC thread, deletes itself in OnDone (after Finish).
// Finish is never called while the job is with the pool (after submission the call finishes
// only on the job's outcome, which the stream delivers last), so the pool's one answer always
// finds the call alive. Threads: one operation in flight at a time, so the reactions need no
// lock; the worker touches the call only through the stream, whose `resume` hands it the right
// to write; OnCancel runs concurrently and touches only atomics and the stream. The call's
// design (backpressure, cancellation) is in server/README.md.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <grpcpp/grpcpp.h>

#include "common/grid.h"
#include "gpu/voxelizer.h"
#include "server/call_registry.h"
#include "server/job_queue.h"
#include "server/reaction_order.h"
#include "server/request_validation.h"
#include "server/service_state.h"
#include "server/slab_stream.h"
#include "voxelizer/v1/voxelizer.grpc.pb.h"

namespace voxel::server {

class VoxelizeCall final
    : public grpc::ServerBidiReactor<voxelizer::v1::VoxelizeRequest,
                                     voxelizer::v1::VoxelizeResponse> {
 public:
  // `admission`: the service's verdict on the caller (its credentials); not OK ends the call
  // with it at once.
  VoxelizeCall(grpc::CallbackServerContext* context, const ServiceState& state,
               std::string job_id, const Status& admission);

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  using Clock = std::chrono::steady_clock;

  ~VoxelizeCall() override = default;  // only OnDone deletes
  void HandleRequest();  // one message read
  void StartJob();       // half-close: validate, decode, admit, hand to the pool
  // The pool's answer, on a worker thread (or inline when the pool refuses the job), after the
  // last slab: ends the stream. Touches nothing the reactions own.
  void OnJobDone(StatusOr<gpu::VoxelizeStats> stats, double queue_ms);
  // The header for the stream, on the worker, before the first slab.
  voxelizer::v1::VolumeHeader HeaderFor(const gpu::VoxelizeStats& so_far) const;
  // Writes the stream's next message, finishes on its outcome, or leaves the right to write
  // with the stream until it has more.
  void WriteNext();
  // StartRead / StartWrite of the member message, after order_.Step().
  void Read();
  void Write();
  // Logs, counts and finishes the call; touches nothing of *this afterwards.
  void FinishCall(const Status& status);
  // FinishCall for a refusal that can succeed later (a full budget, queue or decoder queue),
  // with the retry-pushback trailer that tells clients so.
  void FinishRetryLater(const Status& status);
  // The status for a stream that broke or a job that stopped early: the token's reason
  // (deadline or cancellation) when it has one.
  Status StoppedStatus(const std::string& what) const;

  grpc::CallbackServerContext* const context_;
  const ServiceState state_;
  const std::string job_id_;
  const Clock::time_point start_;
  bool server_bound_ = false;  // the token's deadline is --max-call-ms, not the client's
  const std::shared_ptr<gpu::CancelToken> token_;  // the deadline; cancelled by OnCancel
  CallRegistry::Registration registration_;
  std::atomic<bool> deadline_passed_{false};  // set by OnCancel
  ReactionOrder order_;

  // Upload.
  voxelizer::v1::VoxelizeRequest request_;
  std::optional<RequestOptions> options_;
  std::string label_;
  std::string upload_;
  std::optional<Clock::time_point> first_chunk_;
  JobQueue::UploadHold upload_hold_;  // upload_'s capacity, in the memory budget
  std::shared_ptr<UploadWatchdog::Watch> upload_watch_;  // while uploading, if a watchdog runs
  // Ends the watch (idempotent); after it the watchdog no longer touches context_.
  void StopUploadWatch();

  // Job and stream.
  Grid grid_;
  uint32_t x_begin_ = 0, x_end_ = 0;  // the slabs the reply holds
  std::shared_ptr<JobQueue::Ticket> ticket_;  // memory stays reserved while streaming
  std::map<std::string, double> stage_ms_;  // upload and decode; the worker's go with the stream
  const std::unique_ptr<SlabStream> stream_;
  bool write_failed_ = false;
  Clock::time_point last_progress_;  // the worker's last Progress (job.sink only)
  voxelizer::v1::VoxelizeResponse response_;  // the one write in flight
};

}  // namespace voxel::server
