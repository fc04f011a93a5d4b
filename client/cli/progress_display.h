// The progress bar of a `voxelize` run: one status line on a terminal, redrawn in place, with
// the overall count and each file in flight (its stage and, where known, its fraction), and the
// per-file summary lines printed above it. Thread-safe: batch workers report from their threads.
// Disabled (a terminal that is not one, or --quiet), it draws nothing but still prints lines
// given to PrintLine unless they are summaries and the run is quiet.
#pragma once

#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

namespace voxel::client {

class ProgressDisplay {
 public:
  // `out` is where everything goes (stderr); `draw` enables the status line; `summaries`
  // enables PrintSummary.
  ProgressDisplay(FILE* out, bool draw, bool summaries, size_t total_files);
  ~ProgressDisplay();  // clears the status line

  // A file started, moved to `stage` ("load", "upload", "queue+voxelize", "download", "write",
  // "retry in 2.0 s", ...), or finished. fraction < 0: not known.
  void Update(size_t file, std::string_view name, std::string_view stage, double fraction);
  void Finished(size_t file, bool ok);

  void PrintSummary(const std::string& line);  // a file's one-line summary (not when quiet)
  void PrintError(const std::string& line);    // always

  // The status line for the current state, `width` columns at most (exposed for tests).
  std::string Render(size_t width) const;

 private:
  struct InFlight {
    std::string name;
    std::string stage;
    double fraction = -1.0;
  };
  std::string RenderLocked(size_t width) const;
  void RedrawLocked();
  void PrintLocked(const std::string& line);

  FILE* const out_;
  const bool draw_;
  const bool summaries_;
  const size_t total_;
  mutable std::mutex mutex_;
  size_t done_ = 0;
  size_t failed_ = 0;
  std::map<size_t, InFlight> in_flight_;
  std::chrono::steady_clock::time_point last_draw_{};
  bool line_shown_ = false;
};

// Whether a progress bar belongs on `file`: a terminal that is not "dumb".
bool IsInteractiveTerminal(FILE* file);

}  // namespace voxel::client
