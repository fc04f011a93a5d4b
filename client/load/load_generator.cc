#include "client/load/load_generator.h"

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <thread>

#include "client/load/invalid_requests.h"
#include "client/lib/voxelizer_client.h"

namespace voxel::client {
namespace {

using Clock = std::chrono::steady_clock;

// The pause after the n-th UNAVAILABLE in a row (n >= 1): 20 ms doubling to 1 s. A closed loop
// against a stopped or restarting server otherwise retries as fast as calls fail.
std::chrono::milliseconds UnavailableBackoff(int n) {
  return std::chrono::milliseconds(std::min<int64_t>(1000, int64_t(20) << std::min(n - 1, 10)));
}

}  // namespace

LoadRun RunLoad(const LoadPlan& plan, const std::vector<LoadTestMesh>& meshes) {
  // Separate channels are separate connections only with a subchannel pool of their own.
  std::vector<std::unique_ptr<VoxelizerClient>> clients;
  for (unsigned c = 0; c < std::max(1u, plan.connections); ++c)
    for (const std::string& target : plan.targets)
      clients.push_back(std::make_unique<VoxelizerClient>(
          MakeChannel(target, plan.credentials, /*own_connection=*/true), ClientLimits{},
          plan.credentials.bearer_token));

  const Clock::time_point start = Clock::now();
  const Clock::time_point end = start + plan.duration;
  std::atomic<uint64_t> next{0};
  std::mutex mutex;
  LoadRun run;

  // Claims the next call's index, waiting for its start time in open loop; false when done.
  auto claim = [&](uint64_t* index) {
    *index = next++;
    if (plan.total > 0 && *index >= plan.total) return false;
    if (plan.rps > 0) {
      const auto due = start + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(double(*index) / plan.rps));
      if (plan.total == 0 && due >= end) return false;
      std::this_thread::sleep_until(due);
    }
    return plan.total > 0 || Clock::now() < end;
  };

  // Made once per mesh, at the first resolution.
  std::vector<std::vector<InvalidRequest>> invalid;
  if (plan.invalid_fraction > 0) {
    JobSettings job = plan.job;
    job.resolution = plan.resolutions.front();
    job.voxel_size = 0.0;
    for (const LoadTestMesh& mesh : meshes)
      invalid.push_back(MakeInvalidRequests(mesh.draco, ToWireOptions(job, "load invalid " + mesh.name)));
  }
  // Call i is invalid when floor((i + 1) f) passes an integer: evenly spread, f of them.
  auto invalid_for = [&](uint64_t i) -> const InvalidRequest* {
    const double f = plan.invalid_fraction;
    if (invalid.empty() || uint64_t(double(i + 1) * f) == uint64_t(double(i) * f)) return nullptr;
    const std::vector<InvalidRequest>& kinds = invalid[i % meshes.size()];
    return &kinds[uint64_t(double(i) * f) % kinds.size()];
  };

  auto work = [&]() {
    uint64_t i = 0;
    int unavailable_in_a_row = 0;
    while (claim(&i)) {
      const LoadTestMesh& mesh = meshes[i % meshes.size()];
      JobSettings job = plan.job;
      job.resolution = plan.resolutions[i % plan.resolutions.size()];
      job.voxel_size = 0.0;
      const VoxelizerClient& client = *clients[i % clients.size()];
      const InvalidRequest* bad = invalid_for(i);
      CallRecord record;
      record.upload_bytes = bad ? bad->draco.size() : mesh.draco.size();
      if (bad) record.expected = bad->expected;
      const Clock::time_point t = Clock::now();
      StatusOr<RemoteResult> result =
          bad ? client.Voxelize(bad->draco, bad->options, plan.deadline)
              : client.Voxelize(mesh.draco, ToWireOptions(job, "load " + mesh.name), plan.deadline);
      record.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - t).count();
      record.code = result.status().code();
      if (result.ok()) {
        record.voxels = result->grid.VoxelCount();
        record.solid = result->summary.solid_voxels();
      } else {
        record.message = result.status().message();
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        run.calls.push_back(std::move(record));
      }
      // Open loop keeps its schedule; a closed loop backs off while the server is away.
      if (result.status().code() != StatusCode::kUnavailable) {
        unavailable_in_a_row = 0;
      } else if (plan.rps == 0) {
        client.PauseBeforeRetry(UnavailableBackoff(++unavailable_in_a_row));
      }
    }
  };
  std::vector<std::thread> workers;
  for (unsigned w = 0; w < std::max(1u, plan.concurrency); ++w) workers.emplace_back(work);
  for (std::thread& t : workers) t.join();
  run.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  return run;
}

}  // namespace voxel::client
