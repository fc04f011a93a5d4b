// Carries one call's reply from the worker that makes it to the reactor that writes it, so that
// the first VoxelRuns leave while the engine is still sweeping and no volume of the grid is held:
// the worker encodes each finished x slab (runs, crc32 and count accumulated as it goes) and
// queues the messages; the reactor writes them one at a time as gRPC completes each write.
//
// Who writes: exactly one of the two sides holds the right to start the next write. The reactor
// holds it while a write is in flight; when it finds the queue empty it hands the right to the
// stream (Next returns kWait) and the producer that queues the next item calls `resume`, on
// its own thread and without the lock, which must then call Next and write what it gets.
//
// Backpressure: the producer runs ahead of the client by at most `buffer_bytes` of queued runs,
// then waits for the client; a client that reads nothing for `stall_timeout` while the buffer is
// full fails the job RESOURCE_EXHAUSTED, so a stalled reader holds a worker for a bounded time.
// Its write in flight never completes by itself, and the outcome can only follow it, so the
// producer then calls `break_write` (which must make that write complete, failed: the reactor
// cancels the call).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "common/bit_volume.h"
#include "common/rle.h"
#include "common/status.h"
#include "server/slab_chunker.h"
#include "voxelizer/v1/voxelizer.pb.h"

namespace voxel::server {

// Engine counts the summary carries as they are (VolumeSummary's fields of the same names).
struct SummaryCounts {
  uint64_t winding_evaluations = 0;
  uint64_t winding_voxels = 0;
  uint64_t readback_bytes = 0;
};

struct SlabStreamLimits {
  size_t chunk_bytes = kDefaultChunkBytes;         // VoxelRuns payload per message
  size_t buffer_bytes = size_t(64) << 20;          // queued runs before the producer waits
  std::chrono::milliseconds stall_timeout{30'000};  // a full buffer's wait for the client
};

class SlabStream {
 public:
  SlabStream(SlabStreamLimits limits, std::function<void()> resume,
             std::function<void()> break_write = nullptr);
  SlabStream(const SlabStream&) = delete;
  SlabStream& operator=(const SlabStream&) = delete;

  // Producer side, one thread at a time, in this order: Start, AddSlab for x = 0, 1, ...,
  // then End. An error from Start or AddSlab (the reader stopped, or stalled) ends the job.
  Status Start(voxelizer::v1::VolumeHeader header);
  Status AddSlab(uint32_t x, const BitVolume& slab);
  // A Progress message, queued in order with the rest; any time before End, from any side
  // that is the producer at the time (the call before submission, then the worker).
  Status Progress(voxelizer::v1::Progress progress);
  // The job's outcome, the last item: OK queues the last runs and the summary (its crc32 and
  // solid count are the stream's own; `stage_ms` joins the time spent encoding; `counts` are
  // copied in); an error is what the call finishes with. Called once, also when Start never was.
  void End(const Status& outcome, std::map<std::string, double> stage_ms,
           SummaryCounts counts = {});

  // Writer side (the reactor, or `resume`'s caller).
  enum class Step { kWrite, kFinish, kWait };
  // kWrite: write *message. kFinish: the outcome is *status and nothing is left to write.
  // kWait: nothing yet; `resume` will come.
  Step Next(voxelizer::v1::VoxelizeResponse* message, Status* status);
  // The reader is gone (cancelled, or a write failed): queued messages are dropped, waiting
  // and later producer calls fail, and Next still delivers End's outcome. Any thread.
  void Stop();
  bool stopped();  // Stop was called

 private:
  struct Item {
    std::optional<voxelizer::v1::VoxelizeResponse> message;  // else the outcome
    Status outcome;
    size_t bytes = 0;
  };
  // Queues an item and resumes a waiting writer.
  Status Push(Item item, bool wait_for_room);
  Status Queue(RunsChunk chunk, bool wait_for_room);

  const SlabStreamLimits limits_;
  const std::function<void()> resume_;
  const std::function<void()> break_write_;
  // Producer-only state.
  SlabChunker chunker_;
  VolumeChecksum checksum_;
  double encode_ms_ = 0.0;

  std::mutex mutex_;
  std::condition_variable room_;
  std::deque<Item> queue_;
  size_t queued_bytes_ = 0;
  uint64_t taken_ = 0;          // messages the writer has taken
  bool writer_waiting_ = true;  // no write in flight: the next Push resumes the writer
  bool stopped_ = false;
};

}  // namespace voxel::server
