#include "server/slab_stream.h"

#include <utility>

namespace voxel::server {
namespace {

namespace v1 = ::voxelizer::v1;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

}  // namespace

SlabStream::SlabStream(SlabStreamLimits limits, std::function<void()> resume,
                       std::function<void()> break_write)
    : limits_(limits), resume_(std::move(resume)), break_write_(std::move(break_write)),
      chunker_(limits.chunk_bytes) {}

Status SlabStream::Start(v1::VolumeHeader header) {
  Item item;
  item.message.emplace();
  *item.message->mutable_header() = std::move(header);
  return Push(std::move(item), /*wait_for_room=*/false);
}

Status SlabStream::Progress(v1::Progress progress) {
  Item item;
  *item.message.emplace().mutable_progress() = std::move(progress);
  return Push(std::move(item), /*wait_for_room=*/false);
}

Status SlabStream::AddSlab(uint32_t x, const BitVolume& slab) {
  const Clock::time_point t = Clock::now();
  std::vector<uint32_t> runs = EncodeRuns(slab, 0, 1);
  checksum_.Add(slab);
  std::optional<RunsChunk> chunk = chunker_.Add(x, std::move(runs));
  encode_ms_ += MsSince(t);
  if (!chunk) return Status::Ok();
  return Queue(std::move(*chunk), /*wait_for_room=*/true);
}

Status SlabStream::Queue(RunsChunk chunk, bool wait_for_room) {
  Item item;
  item.bytes = chunk.runs.size() * sizeof(uint32_t);
  v1::VoxelRuns* runs = item.message.emplace().mutable_runs();
  runs->set_x_begin(chunk.x_begin);
  runs->set_x_end(chunk.x_end);
  runs->mutable_runs()->Add(chunk.runs.begin(), chunk.runs.end());
  return Push(std::move(item), wait_for_room);
}

void SlabStream::End(const Status& outcome, std::map<std::string, double> stage_ms,
                     SummaryCounts counts) {
  Status final_status = outcome;
  if (final_status.ok()) {
    if (std::optional<RunsChunk> last = chunker_.Flush())
      final_status = Queue(std::move(*last), /*wait_for_room=*/true);
  }
  if (final_status.ok()) {
    Item item;
    v1::VolumeSummary* summary = item.message.emplace().mutable_summary();
    const Clock::time_point t = Clock::now();
    summary->set_solid_voxels(checksum_.solid_voxels());
    summary->set_crc32(checksum_.Finish());
    summary->set_winding_evaluations(counts.winding_evaluations);
    summary->set_winding_voxels(counts.winding_voxels);
    summary->set_readback_bytes(counts.readback_bytes);
    stage_ms["encode"] += encode_ms_ + MsSince(t);
    for (const auto& [stage, ms] : stage_ms) (*summary->mutable_stage_ms())[stage] = ms;
    final_status = Push(std::move(item), /*wait_for_room=*/false);
  }
  Item last;
  last.outcome = final_status;
  (void)Push(std::move(last), /*wait_for_room=*/false);
}

Status SlabStream::Push(Item item, bool wait_for_room) {
  bool resume = false;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (item.message) {
      if (stopped_) return Cancelled("the reader of the reply is gone");
      if (wait_for_room && queued_bytes_ > limits_.buffer_bytes) {
        // The stall clock restarts whenever the reader takes a message.
        const auto has_room = [&] { return stopped_ || queued_bytes_ <= limits_.buffer_bytes; };
        size_t taken = taken_;
        while (!room_.wait_for(lock, limits_.stall_timeout, has_room)) {
          if (taken_ != taken) {
            taken = taken_;
            continue;
          }
          lock.unlock();
          if (break_write_) break_write_();
          return ResourceExhausted("reply: the client read nothing for " +
                                   std::to_string(limits_.stall_timeout.count()) +
                                   " ms while the server's buffer for its reply was full");
        }
        if (stopped_) return Cancelled("the reader of the reply is gone");
      }
    }
    queued_bytes_ += item.bytes;
    queue_.push_back(std::move(item));
    resume = writer_waiting_;
    writer_waiting_ = false;
  }
  if (resume) resume_();
  return Status::Ok();
}

SlabStream::Step SlabStream::Next(v1::VoxelizeResponse* message, Status* status) {
  std::lock_guard<std::mutex> lock(mutex_);
  while (!queue_.empty()) {
    Item& front = queue_.front();
    if (!front.message) {
      *status = front.outcome;
      queue_.pop_front();
      return Step::kFinish;
    }
    queued_bytes_ -= front.bytes;
    ++taken_;
    const bool drop = stopped_;
    if (!drop) *message = std::move(*front.message);
    queue_.pop_front();
    room_.notify_all();
    if (!drop) return Step::kWrite;
  }
  writer_waiting_ = true;
  return Step::kWait;
}

bool SlabStream::stopped() {
  std::lock_guard<std::mutex> lock(mutex_);
  return stopped_;
}

void SlabStream::Stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  stopped_ = true;
  room_.notify_all();
}

}  // namespace voxel::server
