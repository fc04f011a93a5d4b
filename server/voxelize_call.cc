#include "server/voxelize_call.h"

#include <algorithm>
#include <optional>
#include <utility>

#include <spdlog/spdlog.h>

#include "io/draco_header.h"
#include "rpc/grpc_status.h"
#include "server/mesh_decoding.h"
#include "server/pool_job.h"
#include "server/wire_options.h"

namespace voxel::server {
namespace {

namespace v1 = ::voxelizer::v1;

// What decoding a mesh of these counts holds at its peak: Draco's decoder (draco_decoder peaks
// at 313 MB on tests/data/grid_bomb.drc, 4.5M faces and 2.25M vertices: ~70 bytes a face) and
// our copy of the mesh (12 bytes a face and a vertex), with a third more for margin.
uint64_t DecodeBytes(const io::DracoMeshCounts& counts) {
  return counts.faces * 96 + counts.vertices * 48;
}

using Clock = std::chrono::steady_clock;

constexpr std::chrono::milliseconds kProgressInterval{250};

v1::Progress ProgressOf(const std::string& stage, double fraction) {
  v1::Progress progress;
  progress.set_stage(stage);
  progress.set_fraction(fraction);
  return progress;
}

// A queue slot frees when a job ends: typically tens to hundreds of milliseconds.
constexpr char kRetryPushbackMs[] = "250";

double MsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The client's deadline or the server's --max-call-ms, whichever comes first; `server_bound`
// says it is the server's. gRPC gives the deadline on the system clock (time_point::max() when
// there is none); the engine checks a steady one.
std::shared_ptr<gpu::CancelToken> TokenFor(const grpc::CallbackServerContext& context,
                                           std::chrono::milliseconds max_call_time,
                                           bool* server_bound) {
  const auto now = std::chrono::system_clock::now();
  const auto client_left = context.deadline() - now;
  *server_bound = client_left > max_call_time;
  const auto left = std::min<std::chrono::system_clock::duration>(client_left, max_call_time);
  return std::make_shared<gpu::CancelToken>(Clock::now() +
                                            std::chrono::duration_cast<Clock::duration>(left));
}

}  // namespace

VoxelizeCall::VoxelizeCall(grpc::CallbackServerContext* context, const ServiceState& state,
                           std::string job_id, const Status& admission)
    : context_(context), state_(state), job_id_(std::move(job_id)), start_(Clock::now()),
      token_(TokenFor(*context, state.max_call_time, &server_bound_)),
      stream_(std::make_unique<SlabStream>(
          state.stream_limits,
          [this] {
            order_.Step();
            WriteNext();
          },
          [this] { context_->TryCancel(); })) {
  if (!admission.ok()) {
    spdlog::warn("job={} refused for {}: {}", job_id_, context_->peer(), admission.message());
    FinishCall(admission);
    return;
  }
  bool accepted = false;
  registration_ = state_.calls->Register(token_, &accepted);
  if (!accepted) {
    FinishCall(Unavailable("server is draining; retry on another replica"));
    return;
  }
  spdlog::debug("job={} call from {}", job_id_, context_->peer());
  upload_hold_ = state_.queue->HoldForUpload();
  if (state_.uploads != nullptr) upload_watch_ = state_.uploads->Start(context_);
  Read();
}

void VoxelizeCall::StopUploadWatch() {
  if (upload_watch_) upload_watch_->Stop();
}

void VoxelizeCall::Read() {
  order_.Step();
  StartRead(&request_);
}

void VoxelizeCall::Write() {
  order_.Step();
  StartWrite(&response_);
}

void VoxelizeCall::OnReadDone(bool ok) {
  order_.Step();
  if (ok) {
    if (upload_watch_) upload_watch_->Touch();
    HandleRequest();
    return;
  }
  // No more messages: the client half-closed, or the call broke (cancelled, deadline, idle).
  StopUploadWatch();
  if (upload_watch_ && upload_watch_->expired()) {
    FinishCall(Cancelled("upload: the client sent nothing for " +
                         std::to_string(state_.uploads->idle_timeout().count()) +
                         " ms (--upload-idle-ms); call cancelled"));
    return;
  }
  if (context_->IsCancelled() || !token_->Check().ok()) {
    FinishCall(StoppedStatus("call cancelled during upload"));
    return;
  }
  if (first_chunk_) stage_ms_["upload"] = MsBetween(*first_chunk_, Clock::now());
  // Decoding can take seconds: never on gRPC's callback thread (decode_executor.h). No
  // reaction is pending now, so the call is the decode thread's until it finishes or queues.
  if (state_.decoders == nullptr) {
    StartJob();
  } else if (!state_.decoders->Post([this] {
               order_.Step();
               StartJob();
             })) {
    FinishRetryLater(ResourceExhausted("decoders busy: " + std::to_string(state_.decoders->queued()) +
                                       " uploads wait to be decoded; retry later"));
  }
}

void VoxelizeCall::HandleRequest() {
  switch (request_.part_case()) {
    case v1::VoxelizeRequest::kOptions:
      if (options_) {
        FinishCall(InvalidArgument("options: sent twice; send exactly one options message, first"));
        return;
      }
      options_ = FromWireOptions(request_.options());
      break;
    case v1::VoxelizeRequest::kMeshChunk: {
      if (!options_) {
        FinishCall(InvalidArgument("options: missing; the first message must carry options"));
        return;
      }
      const std::string& chunk = request_.mesh_chunk();
      if (chunk.size() > state_.max_upload_bytes - upload_.size()) {
        FinishCall(ResourceExhausted("mesh_chunk: upload exceeds the server's max_upload_bytes of " +
                                     std::to_string(state_.max_upload_bytes) + " bytes"));
        return;
      }
      if (!first_chunk_) first_chunk_ = Clock::now();
      if (const size_t needed = upload_.size() + chunk.size(); needed > upload_.capacity()) {
        // Grown as std::string would (doubling, here at most to the upload limit), but only
        // once the memory budget holds the new capacity.
        const size_t capacity = std::max<size_t>(
            needed, std::min<uint64_t>(2 * uint64_t(upload_.capacity()), state_.max_upload_bytes));
        if (!upload_hold_.GrowTo(capacity)) {
          FinishRetryLater(ResourceExhausted(
              "memory budget: uploads and admitted jobs hold the server's memory_budget_bytes (" +
              std::to_string(state_.queue->limits().memory_budget_bytes >> 20) +
              " MiB) now; retry later"));
          return;
        }
        upload_.reserve(capacity);
      }
      upload_.append(chunk);
      break;
    }
    case v1::VoxelizeRequest::PART_NOT_SET:
      FinishCall(InvalidArgument("part: a request message must set options or mesh_chunk"));
      return;
  }
  request_.Clear();
  Read();
}

void VoxelizeCall::StartJob() {
  if (!options_) {
    FinishCall(InvalidArgument("options: missing; the first message must carry options"));
    return;
  }
  StatusOr<ValidatedOptions> options = ValidateOptions(*options_, state_.request_limits);
  if (!options.ok()) {
    FinishCall(options.status());
    return;
  }
  label_ = options->label;

  // The decode's own memory (Draco's buffers and the mesh it makes) is held in the budget with
  // the upload before it runs, from the counts the header declares.
  if (const std::optional<io::DracoMeshCounts> counts = io::PeekDracoMeshCounts(upload_)) {
    const uint64_t decode_bytes = DecodeBytes(*counts);
    if (!upload_hold_.GrowTo(upload_hold_.bytes() + decode_bytes)) {
      // Over what jobs may ever use, a retry cannot help; otherwise the budget is busy now.
      const uint64_t budget = state_.queue->job_budget_bytes();
      const std::string what = "memory budget: decoding this mesh (" + std::to_string(counts->faces) +
                               " triangles) needs about " + std::to_string(decode_bytes >> 20) +
                               " MiB, more than ";
      if (decode_bytes > budget) {
        FinishCall(ResourceExhausted(what + "the " + std::to_string(budget >> 20) +
                                     " MiB of memory_budget_bytes that jobs may use; send a smaller mesh"));
      } else {
        FinishRetryLater(ResourceExhausted(what + "is free now; retry later"));
      }
      return;
    }
  }
  const Clock::time_point decode_start = Clock::now();
  StatusOr<Mesh> decoded = DecodeUploadedMesh(upload_, state_.mesh_limits);
  if (!decoded.ok()) {
    FinishCall(decoded.status());
    return;
  }
  stage_ms_["decode"] = MsBetween(decode_start, Clock::now());
  StatusOr<Grid> grid = FitRequestGrid(TriangleBounds(decoded.value()), options.value());
  if (!grid.ok()) {
    FinishCall(grid.status());
    return;
  }
  if (Status check = token_->Check(); !check.ok()) {
    FinishCall(check);
    return;
  }
  if (state_.calls->draining()) {
    FinishCall(Unavailable("server is draining; retry on another replica"));
    return;
  }
  const uint64_t upload_bytes = upload_.size();
  // The job's estimate counts the upload again, as long as it is held: the hold goes first.
  upload_hold_.Release();
  bool retry_later = false;
  StatusOr<std::shared_ptr<JobQueue::Ticket>> ticket = state_.queue->Admit(
      EstimateJobBytes(decoded.value(), grid.value(), options->engine, state_.engine_memory,
                       upload_bytes, state_.stream_limits.buffer_bytes),
      &retry_later);
  if (!ticket.ok()) {
    if (retry_later) {
      FinishRetryLater(ticket.status());
    } else {
      FinishCall(ticket.status());
    }
    return;
  }
  ticket_ = ticket.value();
  grid_ = grid.value();
  x_begin_ = options->engine.x_begin;
  x_end_ = std::min(options->engine.x_end, grid_.dims.x);
  std::string().swap(upload_);  // decoded: the bytes are no longer needed

  const Grid& g = grid_;
  spdlog::info("job={} admitted: label='{}' upload={} B triangles={} grid={}x{}x{} "
               "estimate={} MiB",
               job_id_, label_, upload_bytes, decoded->triangles.size(), g.dims.x, g.dims.y,
               g.dims.z, ticket_->bytes() >> 20);

  PoolJob job;
  job.job_id = job_id_;
  job.mesh = std::make_shared<const Mesh>(std::move(decoded).value());
  job.grid = grid_;
  job.options = options->engine;
  job.token = token_;
  job.ticket = ticket_;
  job.calls = state_.calls;
  job.worker_kept_bytes = state_.worker_kept_bytes;
  job.start = [this](const gpu::VoxelizeStats& so_far) {
    return stream_->Start(HeaderFor(so_far));
  };
  job.started = [this] { (void)stream_->Progress(ProgressOf("voxelizing", 0.0)); };
  job.sink = [this](uint32_t x, const BitVolume& slab) {
    RETURN_IF_ERROR(stream_->AddSlab(x, slab));
    // Bounded rate: every kProgressInterval and at the last slab.
    const Clock::time_point now = Clock::now();
    if (x + 1 == x_end_ || now - last_progress_ >= kProgressInterval) {
      last_progress_ = now;
      return stream_->Progress(ProgressOf("voxelizing", double(x + 1 - x_begin_) / (x_end_ - x_begin_)));
    }
    return Status::Ok();
  };
  // Before the job is with the pool, so that it precedes whatever the worker sends.
  v1::Progress queued = ProgressOf("queued", 0.0);
  queued.set_queue_position(uint32_t(state_.pool->queued()));
  (void)stream_->Progress(std::move(queued));
  // Nothing of *this may be touched after this call: the answer can come, and the call end,
  // on a worker thread before it returns. The call is alive until then: it never finishes
  // while its job is with the pool.
  RunOnPool(*state_.pool, std::move(job), [this](StatusOr<gpu::VoxelizeStats> stats,
                                                 double queue_ms) {
    OnJobDone(std::move(stats), queue_ms);
  });
}

v1::VolumeHeader VoxelizeCall::HeaderFor(const gpu::VoxelizeStats& stats) const {
  v1::VolumeHeader header;
  header.set_nx(grid_.dims.x);
  header.set_ny(grid_.dims.y);
  header.set_nz(grid_.dims.z);
  header.set_job_id(job_id_);
  header.set_groups(stats.groups);
  header.set_passes(stats.passes[0] + stats.passes[1] + stats.passes[2]);
  header.set_triangles(stats.triangles_in);
  header.set_dropped_triangles(stats.triangles_dropped);
  header.mutable_origin()->set_x(grid_.origin.x);
  header.mutable_origin()->set_y(grid_.origin.y);
  header.mutable_origin()->set_z(grid_.origin.z);
  header.set_voxel_size(grid_.voxel_size);
  header.set_x_begin(x_begin_);
  header.set_x_end(x_end_);
  return header;
}

void VoxelizeCall::OnJobDone(StatusOr<gpu::VoxelizeStats> stats, double queue_ms) {
  if (state_.metrics != nullptr) state_.metrics->ObserveQueueWait(queue_ms / 1000.0);
  std::map<std::string, double> stage_ms;
  stage_ms["queue"] = queue_ms;
  SummaryCounts counts;
  if (stats.ok()) {
    const gpu::VoxelizeStats& s = stats.value();
    for (const auto& [stage, ms] : s.stage_ms) stage_ms[stage] = ms;
    counts.winding_evaluations = s.winding_evaluations;
    counts.winding_voxels = s.winding_voxels;
    counts.readback_bytes = s.readback_bytes;
    spdlog::info("job={} voxelized on {}: {} solid voxels, {} groups, {} passes, {:.1f} ms",
                 job_id_, s.backend, s.solid_voxels, s.groups,
                 s.passes[0] + s.passes[1] + s.passes[2],
                 s.stage_ms.count("total") ? s.stage_ms.at("total") : 0.0);
  }
  stage_ms.erase("total");  // the engine's total; the call's is set as the summary leaves
  // The last use of *this here: the stream may finish the call from here on.
  stream_->End(stats.status(), std::move(stage_ms), counts);
}

void VoxelizeCall::OnWriteDone(bool ok) {
  order_.Step();
  if (!ok) {
    // The job may still be running: it is stopped, and the call finishes on its outcome.
    write_failed_ = true;
    token_->Cancel();
    stream_->Stop();
  }
  WriteNext();
}

void VoxelizeCall::WriteNext() {
  response_.Clear();
  Status outcome;
  switch (stream_->Next(&response_, &outcome)) {
    case SlabStream::Step::kWait:
      return;
    case SlabStream::Step::kFinish:
      // A job that ended well but whose reply could not all be written did not reach the
      // client; a job's own error (e.g. a stalled reader) is the better reason than the
      // failed write it caused.
      if (outcome.ok() && (write_failed_ || stream_->stopped()))
        outcome = StoppedStatus("the stream to the client broke");
      FinishCall(outcome);
      return;
    case SlabStream::Step::kWrite:
      if (response_.has_summary()) {
        auto& summary_ms = *response_.mutable_summary()->mutable_stage_ms();
        for (const auto& [stage, ms] : stage_ms_) summary_ms[stage] = ms;
        summary_ms["total"] = MsBetween(start_, Clock::now());
      }
      Write();
      return;
  }
}

void VoxelizeCall::OnCancel() {
  // Runs concurrently with the other reactions: only atomics are touched. gRPC cancels the call
  // when its deadline passes too; remembering which keeps the outcome DEADLINE_EXCEEDED even
  // though the token then also says cancelled.
  if (std::chrono::system_clock::now() + std::chrono::milliseconds(5) >= context_->deadline())
    deadline_passed_.store(true);
  token_->Cancel();
  stream_->Stop();
}

void VoxelizeCall::OnDone() {
  order_.Step();
  delete this;
}

void VoxelizeCall::FinishRetryLater(const Status& status) {
  // gRFC A6's trailer: clients retry after this pause; without it, RESOURCE_EXHAUSTED is final.
  context_->AddTrailingMetadata("grpc-retry-pushback-ms", kRetryPushbackMs);
  FinishCall(status);
}

Status VoxelizeCall::StoppedStatus(const std::string& what) const {
  Status why = token_->Check();
  if (!why.ok()) return Status(why.code(), what + ": " + why.message());
  return Cancelled(what);
}

void VoxelizeCall::FinishCall(const Status& given) {
  Status status = given.code() == StatusCode::kCancelled && deadline_passed_.load()
                      ? DeadlineExceeded("deadline passed: " + given.message())
                      : given;
  if (status.code() == StatusCode::kDeadlineExceeded && server_bound_)
    status = DeadlineExceeded("the call ran past the server's --max-call-ms of " +
                              std::to_string(state_.max_call_time.count()) + " ms: " +
                              status.message());
  const grpc::Status grpc_status = rpc::ToGrpcStatus(status);
  // The volume and its reservation go before the call counts as finished (OnDone, which would
  // free them anyway, comes later): a client that sees the outcome, or a scrape of it, may send
  // its next call at once and must find the memory budget free.
  ticket_.reset();
  upload_hold_.Release();
  StopUploadWatch();
  state_.outcomes->Count(grpc_status.error_code());
  const double ms = MsBetween(start_, Clock::now());
  if (state_.metrics != nullptr)
    state_.metrics->ObserveCall(grpc_status.error_code(), ms / 1000.0,
                                status.ok() ? grid_.VoxelCount() : 0);
  if (status.ok()) {
    spdlog::info("job={} finished OK in {:.1f} ms", job_id_, ms);
  } else if (status.code() == StatusCode::kInternal) {
    spdlog::error("job={} failed after {:.1f} ms: {}", job_id_, ms, status.ToString());
  } else {
    spdlog::info("job={} ended after {:.1f} ms: {}", job_id_, ms, status.ToString());
  }
  order_.Step();
  Finish(grpc_status);
}

}  // namespace voxel::server
