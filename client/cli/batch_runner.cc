#include "client/cli/batch_runner.h"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <mutex>
#include <thread>

#include "client/cli/file_voxelizer.h"

namespace voxel::client {

BatchReport RunBatch(const std::vector<PlannedFile>& plan, const CliOptions& options,
                     const ClientCredentials& credentials, ProgressDisplay& display,
                     FILE* stats_out, BatchProgress& progress) {
  std::vector<size_t> todo;
  std::vector<std::string> reasons(plan.size());  // non-empty: failed
  BatchReport report;
  auto finished = [&](size_t i, bool ok) {
    ++progress.finished;
    display.Finished(i, ok);
  };
  for (size_t i = 0; i < plan.size(); ++i) {
    if (plan[i].skipped) {
      ++report.skipped;
      finished(i, true);
    } else if (!plan[i].refused.ok()) {
      reasons[i] = plan[i].refused.ToString();
      display.PrintError("voxelize: " + plan[i].input + ": " + reasons[i]);
      finished(i, false);
    } else {
      todo.push_back(i);
    }
  }

  const unsigned workers = unsigned(std::max<size_t>(1, std::min<size_t>(options.jobs, todo.size())));
  FileVoxelizer voxelizer(options, credentials, workers);
  std::atomic<size_t> next{0};
  std::mutex stats_mutex;
  auto work = [&](unsigned worker) {
    for (size_t k = next++; k < todo.size(); k = next++) {
      const size_t i = todo[k];
      const std::string name = std::filesystem::path(plan[i].input).filename().string();
      FileResult result = voxelizer.Run(plan[i], worker, [&](std::string_view stage, double f) {
        display.Update(i, name, stage, f);
      });
      if (result.status.ok()) {
        ++progress.written;
        display.PrintSummary(result.summary);
        if (!result.stats_json.empty()) {
          std::lock_guard<std::mutex> lock(stats_mutex);
          std::fprintf(stats_out, "%s\n", result.stats_json.c_str());
          std::fflush(stats_out);
        }
      } else {
        reasons[i] = result.summary;
        display.PrintError("voxelize: " + plan[i].input + ": " + result.summary);
      }
      finished(i, result.status.ok());
    }
  };
  std::vector<std::thread> threads;
  for (unsigned w = 1; w < workers; ++w) threads.emplace_back(work, w);
  work(0);
  for (std::thread& t : threads) t.join();

  for (size_t i = 0; i < plan.size(); ++i) {
    if (!reasons[i].empty()) {
      report.failures.push_back({plan[i].input, reasons[i]});
    } else if (!plan[i].skipped) {
      ++report.succeeded;
    }
  }
  return report;
}

std::string FormatReport(const BatchReport& report) {
  const size_t total = report.succeeded + report.skipped + report.failures.size();
  std::string text = std::to_string(total) + (total == 1 ? " file: " : " files: ") +
                     std::to_string(report.succeeded) + " succeeded";
  if (report.skipped > 0) text += ", " + std::to_string(report.skipped) + " skipped (outputs exist)";
  text += ", " + std::to_string(report.failures.size()) + " failed";
  if (report.failures.empty()) return text;
  text += ":";
  for (const BatchReport::Failure& f : report.failures) text += "\n  " + f.input + ": " + f.reason;
  return text;
}

}  // namespace voxel::client
