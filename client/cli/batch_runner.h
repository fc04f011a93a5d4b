// Runs a planned batch: up to --jobs files in flight, each one's progress on the display, its
// summary when it ends; then the final report. Failures never stop the other files.
#pragma once

#include <atomic>
#include <cstdio>
#include <string>
#include <vector>

#include "client/lib/channel_security.h"
#include "client/cli/cli_options.h"
#include "client/cli/file_plan.h"
#include "client/cli/progress_display.h"

namespace voxel::client {

struct BatchReport {
  size_t succeeded = 0;
  size_t skipped = 0;
  struct Failure {
    std::string input;
    std::string reason;
  };
  std::vector<Failure> failures;  // in plan order
};

// How far a running batch has got, for a thread that reports while it runs (the interrupt
// summary): each count only grows, and is safe to read at any time.
struct BatchProgress {
  std::atomic<size_t> finished{0};  // files ended: written, skipped or failed
  std::atomic<size_t> written{0};   // files whose outputs were all written
};

// --stats JSON lines go to `stats_out` (stdout), one per file as it ends.
// `credentials`: for --server (LoadCredentials of options.security).
BatchReport RunBatch(const std::vector<PlannedFile>& plan, const CliOptions& options,
                     const ClientCredentials& credentials, ProgressDisplay& display,
                     FILE* stats_out, BatchProgress& progress);

// "3 files: 1 succeeded, 1 skipped (outputs exist), 1 failed:" then one line per failure.
std::string FormatReport(const BatchReport& report);

}  // namespace voxel::client
