// The `voxelize` command: mesh files in, voxel files out, through a server or in-process.
// Flags are parsed once (cli_options.h); the files are planned before any work (file_plan.h),
// then run (batch_runner.h); SIGINT and SIGTERM end a batch without leaving temporaries
// (interrupt_handler.h).

#include <cstdio>
#include <string>

#include "client/cli/batch_runner.h"
#include "client/cli/cli_options.h"
#include "client/cli/file_plan.h"
#include "client/cli/interrupt_handler.h"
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
    const bool draw = !options.quiet && IsInteractiveTerminal(stderr);
    const size_t total = plan->size();
    BatchProgress progress;
    // Before the batch's workers, gRPC and the engines start, so that they inherit its mask.
    // Nothing above starts a thread (the health check has returned); the only older ones,
    // log4cplus's pool (loaded with OpenVDB), block every signal themselves.
    const InterruptHandler interrupts([&](const char* signal_name) {
      const std::string files = std::to_string(total) + (total == 1 ? " file" : " files");
      return std::string(draw ? "\r\033[K" : "") + "voxelize: interrupted by " + signal_name +
             " after " + std::to_string(progress.finished) + " of " + files + " (" +
             std::to_string(progress.written) + " written); partial outputs removed\n";
    });
    ProgressDisplay display(stderr, draw, !options.quiet, total);
    report = RunBatch(plan.value(), options, credentials.value(), display, stdout, progress);
  }
  // One file: its summary or error has said it all; a batch ends with the whole story.
  const bool single = plan->size() == 1;
  if (!single || report.skipped > 0) {
    if (!options.quiet || !report.failures.empty())
      std::fprintf(stderr, "%s\n", FormatReport(report).c_str());
  }
  return report.failures.empty() ? 0 : kExitFailed;
}
