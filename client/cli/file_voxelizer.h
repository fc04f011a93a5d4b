// Voxelizes one planned file, through a server (with retries) or in this process, and writes
// its outputs. One instance serves a whole run; Run may be called from several threads at once,
// each passing its own worker index (local engines are per worker: one EGL context each).
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "client/lib/channel_security.h"
#include "client/cli/cli_options.h"
#include "client/cli/file_plan.h"
#include "client/cli/retry_policy.h"
#include "client/lib/voxelizer_client.h"
#include "common/status.h"
#include "gpu/voxelizer.h"

namespace voxel::client {

struct FileResult {
  Status status;
  std::string summary;  // the one-line summary (success) or the reason (failure)
  std::string stats_json;  // --stats: one JSON object
  int attempts = 0;
};

// (stage, fraction or -1) as the file moves on.
using StageFn = std::function<void(std::string_view stage, double fraction)>;

class FileVoxelizer {
 public:
  FileVoxelizer(const CliOptions& options, const ClientCredentials& credentials, unsigned workers);

  FileResult Run(const PlannedFile& file, unsigned worker, const StageFn& stage);

 private:
  struct Voxelized;  // volume, grid and what to report, from either path
  StatusOr<Voxelized> RunRemote(const PlannedFile& file, const StageFn& stage, int* attempts);
  StatusOr<Voxelized> RunLocal(const PlannedFile& file, unsigned worker, const StageFn& stage);
  StatusOr<const gpu::Voxelizer*> EngineFor(unsigned worker);

  const CliOptions& options_;
  RetryPolicy retry_;
  std::vector<std::unique_ptr<VoxelizerClient>> clients_;  // remote runs: one per target
  std::mutex engines_mutex_;
  std::vector<std::unique_ptr<gpu::Voxelizer>> engines_;  // local runs, one per worker
};

}  // namespace voxel::client
