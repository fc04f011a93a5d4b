// Runs a planned batch: up to --jobs files in flight, each one's progress on the display, its
// summary when it ends; then the final report. Failures never stop the other files.
#pragma once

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

// --stats JSON lines go to `stats_out` (stdout), one per file as it ends.
// `credentials`: for --server (LoadCredentials of options.security).
BatchReport RunBatch(const std::vector<PlannedFile>& plan, const CliOptions& options,
                     const ClientCredentials& credentials, ProgressDisplay& display,
                     FILE* stats_out);

// "3 files: 1 succeeded, 1 skipped (outputs exist), 1 failed:" then one line per failure.
std::string FormatReport(const BatchReport& report);

}  // namespace voxel::client
