#include "client/lib/split_job.h"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <string>
#include <thread>

#include "common/mesh.h"
#include "common/rle.h"
#include "io/draco_decoding.h"
#include "rpc/wire_bounds.h"

namespace voxel::client {
namespace v1 = ::voxelizer::v1;

StatusOr<Grid> FitGridForRequest(std::string_view draco_bytes, const v1::VoxelizeOptions& options) {
  ASSIGN_OR_RETURN(Mesh mesh, io::DecodeDracoMesh(reinterpret_cast<const uint8_t*>(draco_bytes.data()),
                                                 draco_bytes.size()));
  // As the server's request validation makes them; the server's limits are its own to apply.
  GridOptions grid;
  grid.resolution = options.resolution();
  grid.voxel_size = options.voxel_size();
  if (options.has_bounds()) grid.bounds = rpc::BoundsFromWire(options.bounds());
  grid.padding = options.padding();
  grid.cubic = options.cubic();
  grid.max_dim = UINT32_MAX;
  grid.max_voxels = UINT64_MAX;
  return FitGrid(TriangleBounds(mesh), grid);
}

namespace {

bool Retryable(const Status& status, const CallDetails& details) {
  return status.code() == StatusCode::kUnavailable ||
         (status.code() == StatusCode::kResourceExhausted && details.retry_pushback.has_value());
}

// Hands slabs on in x order while the ranges' calls deliver them in any interleaving: the
// range whose turn it is delivers directly, later ones are held as runs.
class OrderedSlabs {
 public:
  OrderedSlabs(const Grid& grid, std::vector<std::pair<uint32_t, uint32_t>> ranges,
               const SlabReceiver& receiver)
      : grid_(grid), ranges_(std::move(ranges)), receiver_(receiver), held_(ranges_.size()),
        done_(ranges_.size(), false) {}

  // A new attempt at range i: what an earlier attempt left held is dropped.
  void StartAttempt(size_t i) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (i != current_) held_[i].clear();
  }

  Status Start(const Grid& grid, const v1::VolumeHeader& header, size_t i) {
    if (grid.dims != grid_.dims || grid.origin != grid_.origin || grid.voxel_size != grid_.voxel_size)
      return Internal("split: the server fitted grid " + Describe(grid) + ", this client " +
                      Describe(grid_) + " (are client and server of one version?)");
    if (header.x_begin() != ranges_[i].first || header.x_end() != ranges_[i].second)
      return Internal("split: asked for slabs [" + std::to_string(ranges_[i].first) + ", " +
                      std::to_string(ranges_[i].second) + "), the server sent [" +
                      std::to_string(header.x_begin()) + ", " + std::to_string(header.x_end()) + ")");
    std::lock_guard<std::mutex> lock(mutex_);
    if (started_) return Status::Ok();
    started_ = true;
    v1::VolumeHeader whole = header;
    whole.set_x_begin(0);
    whole.set_x_end(grid_.dims.x);
    return receiver_.start ? receiver_.start(grid_, whole) : Status::Ok();
  }

  Status Slab(size_t i, uint32_t x, const BitVolume& slab) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (i == current_) {
      if (x < delivered_) return Status::Ok();  // a retry's slab already handed on
      return Deliver(x, slab);
    }
    held_[i].push_back(EncodeRuns(slab, 0, 1));
    return Status::Ok();
  }

  // Range i's call succeeded: the turn moves on past every finished range.
  Status Finish(size_t i) {
    std::lock_guard<std::mutex> lock(mutex_);
    done_[i] = true;
    while (current_ < ranges_.size() && done_[current_]) {
      if (delivered_ != ranges_[current_].second)
        return Internal("split: range [" + std::to_string(ranges_[current_].first) + ", " +
                        std::to_string(ranges_[current_].second) + ") ended at slab " +
                        std::to_string(delivered_));
      ++current_;
      if (current_ < ranges_.size()) RETURN_IF_ERROR(Flush(current_));
    }
    return Status::Ok();
  }

 private:
  static std::string Describe(const Grid& g) {
    return std::to_string(g.dims.x) + "x" + std::to_string(g.dims.y) + "x" + std::to_string(g.dims.z) +
           " at voxel size " + std::to_string(g.voxel_size);
  }

  Status Deliver(uint32_t x, const BitVolume& slab) {
    RETURN_IF_ERROR(receiver_.slab(x, slab));
    delivered_ = x + 1;
    return Status::Ok();
  }

  // Range i's turn came: its held slabs go first, in order.
  Status Flush(size_t i) {
    const glm::uvec3 dims(1, grid_.dims.y, grid_.dims.z);
    uint32_t x = ranges_[i].first;
    for (const std::vector<uint32_t>& runs : held_[i]) {
      RETURN_IF_ERROR(DecodeRunsBySlab(runs.data(), runs.size(), 0, 1, dims,
                                       [&](uint32_t, const BitVolume& slab) { return Deliver(x, slab); }));
      ++x;
    }
    std::vector<std::vector<uint32_t>>().swap(held_[i]);
    return Status::Ok();
  }

  const Grid grid_;
  const std::vector<std::pair<uint32_t, uint32_t>> ranges_;
  const SlabReceiver& receiver_;
  std::mutex mutex_;
  std::vector<std::vector<std::vector<uint32_t>>> held_;  // per range: runs of each held slab
  std::vector<bool> done_;
  size_t current_ = 0;     // the range whose slabs are handed on directly
  uint32_t delivered_ = 0;  // the next x the receiver gets
  bool started_ = false;
};

}  // namespace

StatusOr<RemoteResult> VoxelizeSplit(const std::vector<const VoxelizerClient*>& clients,
                                     std::string_view draco_bytes,
                                     const v1::VoxelizeOptions& options,
                                     const SlabReceiver& receiver, const SplitSettings& settings,
                                     SplitReport* report) {
  if (clients.empty()) return InvalidArgument("split: no server to send the ranges to");
  if (options.x_begin() != 0 || options.x_end() != 0)
    return InvalidArgument("split: the options already ask for an x range");
  ASSIGN_OR_RETURN(const Grid grid, FitGridForRequest(draco_bytes, options));
  const uint32_t nx = grid.dims.x;
  const uint32_t parts = std::clamp<uint32_t>(settings.parts, 1, nx);
  std::vector<std::pair<uint32_t, uint32_t>> ranges;
  for (uint32_t i = 0; i < parts; ++i)
    ranges.emplace_back(uint32_t(uint64_t(nx) * i / parts), uint32_t(uint64_t(nx) * (i + 1) / parts));

  OrderedSlabs ordered(grid, ranges, receiver);
  std::atomic<bool> failed{false};
  std::atomic<uint32_t> retries{0};
  std::vector<StatusOr<RemoteResult>> results(parts, StatusOr<RemoteResult>(Internal("not run")));
  auto run_range = [&](size_t i) {
    v1::VoxelizeOptions range_options = options;
    range_options.set_x_begin(ranges[i].first);
    range_options.set_x_end(ranges[i].second);
    SlabReceiver range_receiver;
    range_receiver.start = [&, i](const Grid& g, const v1::VolumeHeader& header) {
      return ordered.Start(g, header, i);
    };
    range_receiver.slab = [&, i](uint32_t x, const BitVolume& slab) {
      if (failed) return Cancelled("split: another range failed");
      return ordered.Slab(i, x, slab);
    };
    for (int attempt = 0;; ++attempt) {
      const VoxelizerClient& client = *clients[(i + size_t(attempt)) % clients.size()];
      ordered.StartAttempt(i);
      CallDetails details;
      results[i] = client.VoxelizeStreamed(draco_bytes, range_options, range_receiver,
                                           settings.deadline, settings.chunk_bytes, nullptr, &details);
      if (results[i].ok()) {
        if (Status finished = ordered.Finish(i); !finished.ok()) results[i] = finished;
      }
      if (results[i].ok() || failed || attempt >= settings.retries ||
          !Retryable(results[i].status(), details))
        break;
      ++retries;
      client.PauseBeforeRetry(details.retry_pushback.value_or(std::chrono::milliseconds(100 * (attempt + 1))));
    }
    if (!results[i].ok()) failed = true;
  };
  std::vector<std::thread> threads;
  for (size_t i = 0; i < parts; ++i) threads.emplace_back(run_range, i);
  for (std::thread& t : threads) t.join();
  if (report != nullptr) *report = SplitReport{parts, retries.load()};

  // The first range that failed for itself, not because another one did.
  for (const StatusOr<RemoteResult>& r : results)
    if (!r.ok() && r.status().code() != StatusCode::kCancelled) return r.status();
  for (const StatusOr<RemoteResult>& r : results)
    if (!r.ok()) return r.status();

  RemoteResult whole;
  whole.grid = grid;
  whole.header = results[0]->header;
  whole.header.set_x_begin(0);
  whole.header.set_x_end(nx);
  whole.first_runs_ms = results[0]->first_runs_ms;
  uint64_t solid = 0, winding_evaluations = 0, winding_voxels = 0, readback_bytes = 0;
  for (const StatusOr<RemoteResult>& r : results) {
    solid += r->summary.solid_voxels();
    winding_evaluations += r->summary.winding_evaluations();
    winding_voxels += r->summary.winding_voxels();
    readback_bytes += r->summary.readback_bytes();
    for (const auto& [stage, ms] : r->summary.stage_ms()) {
      double& kept = (*whole.summary.mutable_stage_ms())[stage];
      kept = std::max(kept, ms);
    }
  }
  whole.summary.set_solid_voxels(solid);
  whole.summary.set_winding_evaluations(winding_evaluations);
  whole.summary.set_winding_voxels(winding_voxels);
  whole.summary.set_readback_bytes(readback_bytes);
  return whole;
}

}  // namespace voxel::client
