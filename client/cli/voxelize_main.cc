// The `voxelize` command: mesh files in, voxel files out, through a server or in-process.
// Flags are parsed once (cli_options.h); the files are planned before any work (file_plan.h),
// then run (batch_runner.h).

#include <cstdio>

#include "client/cli/batch_runner.h"
#include "client/cli/cli_options.h"
#include "client/cli/file_plan.h"
#include "client/lib/health_check.h"
#include "client/cli/progress_display.h"
#include "client/lib/voxelizer_client.h"

namespace {

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

}  // namespace

int main(int argc, char** argv) {
  using namespace voxel::client;
  const ParsedCli parsed = ParseCli(argc, argv);
  if (!parsed.options) {
    std::fprintf(stderr, "voxelize: %s\n(run voxelize --help for the options)\n",
                 parsed.error.c_str());
    return kExitUsage;
  }
  const CliOptions& options = *parsed.options;
  if (options.help) {
    std::fputs(kCliUsage, stdout);
    return 0;
  }
  const voxel::StatusOr<ClientCredentials> credentials = LoadCredentials(options.security);
  if (!credentials.ok()) {
    std::fprintf(stderr, "voxelize: %s\n", credentials.status().message().c_str());
    return kExitUsage;
  }
  if (!options.health_target.empty()) {
    const auto deadline = options.deadline.count() > 0 ? options.deadline : std::chrono::milliseconds(5000);
    voxel::StatusOr<ServingStatus> health =
        CheckHealth(MakeChannel(options.health_target, credentials.value()), deadline);
    if (!health.ok()) {
      std::fprintf(stderr, "voxelize: %s: %s\n", options.health_target.c_str(),
                   health.status().ToString().c_str());
      return kExitFailed;
    }
    const bool serving = health.value() == ServingStatus::kServing;
    std::printf("%s\n", serving ? "SERVING"
                                 : health.value() == ServingStatus::kNotServing ? "NOT_SERVING" : "UNKNOWN");
    return serving ? 0 : kExitFailed;
  }

  PlanRequest request;
  request.inputs = options.inputs;
  request.outputs = options.outputs;
  request.out_dir = options.out_dir;
  request.formats = options.formats;
  request.skip_existing = options.skip_existing;
  voxel::StatusOr<std::vector<PlannedFile>> plan = PlanFiles(request);
  if (!plan.ok()) {
    std::fprintf(stderr, "voxelize: %s\n", plan.status().ToString().c_str());
    return kExitUsage;
  }

  BatchReport report;
  {
    ProgressDisplay display(stderr, !options.quiet && IsInteractiveTerminal(stderr), !options.quiet,
                            plan->size());
    report = RunBatch(plan.value(), options, credentials.value(), display, stdout);
  }
  // One file: its summary or error has said it all; a batch ends with the whole story.
  const bool single = plan->size() == 1;
  if (!single || report.skipped > 0) {
    if (!options.quiet || !report.failures.empty())
      std::fprintf(stderr, "%s\n", FormatReport(report).c_str());
  }
  return report.failures.empty() ? 0 : kExitFailed;
}
