#include "client/cli/progress_display.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace voxel::client {
namespace {

size_t TerminalWidth(FILE* file) {
  winsize size{};
  if (ioctl(fileno(file), TIOCGWINSZ, &size) == 0 && size.ws_col > 0) return size.ws_col;
  return 80;
}

std::string Bar(double fraction, size_t width) {
  const size_t filled = size_t(std::lround(std::clamp(fraction, 0.0, 1.0) * double(width)));
  return "[" + std::string(filled, '#') + std::string(width - filled, '.') + "]";
}

}  // namespace

bool IsInteractiveTerminal(FILE* file) {
  const char* term = std::getenv("TERM");
  return isatty(fileno(file)) == 1 && !(term != nullptr && std::strcmp(term, "dumb") == 0);
}

ProgressDisplay::ProgressDisplay(FILE* out, bool draw, bool summaries, size_t total_files)
    : out_(out), draw_(draw), summaries_(summaries), total_(total_files) {}

ProgressDisplay::~ProgressDisplay() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (line_shown_) std::fputs("\r\033[K", out_);
  std::fflush(out_);
}

void ProgressDisplay::Update(size_t file, std::string_view name, std::string_view stage,
                             double fraction) {
  std::lock_guard<std::mutex> lock(mutex_);
  InFlight& f = in_flight_[file];
  f.name = name;
  f.stage = stage;
  f.fraction = fraction;
  // Uploads and downloads report per message; a terminal needs no more than ~20 frames/s.
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(50)) return;
  last_draw_ = now;
  RedrawLocked();
}

void ProgressDisplay::Finished(size_t file, bool ok) {
  std::lock_guard<std::mutex> lock(mutex_);
  in_flight_.erase(file);
  ++done_;
  if (!ok) ++failed_;
  RedrawLocked();
}

void ProgressDisplay::PrintSummary(const std::string& line) {
  if (!summaries_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  PrintLocked(line);
}

void ProgressDisplay::PrintError(const std::string& line) {
  std::lock_guard<std::mutex> lock(mutex_);
  PrintLocked(line);
}

void ProgressDisplay::PrintLocked(const std::string& line) {
  if (line_shown_) std::fputs("\r\033[K", out_);
  std::fprintf(out_, "%s\n", line.c_str());
  line_shown_ = false;
  RedrawLocked();
}

void ProgressDisplay::RedrawLocked() {
  if (!draw_) return;
  const std::string line = RenderLocked(TerminalWidth(out_) - 1);
  std::fprintf(out_, "\r%s\033[K", line.c_str());
  std::fflush(out_);
  line_shown_ = true;
}

std::string ProgressDisplay::Render(size_t width) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return RenderLocked(width);
}

std::string ProgressDisplay::RenderLocked(size_t width) const {
  // Files in flight count by how far they are, so the overall bar moves within a file too.
  double progress = double(done_);
  for (const auto& [index, f] : in_flight_) progress += f.fraction > 0 ? f.fraction : 0.0;
  const double overall = total_ == 0 ? 1.0 : progress / double(total_);
  std::string line = Bar(overall, 20) + " " + std::to_string(done_) + "/" + std::to_string(total_);
  if (failed_ > 0) line += " (" + std::to_string(failed_) + " failed)";
  for (const auto& [index, f] : in_flight_) {
    line += " | " + f.name + " " + f.stage;
    if (f.fraction >= 0) line += " " + std::to_string(int(std::floor(f.fraction * 100.0))) + "%";
  }
  if (line.size() > width) line = line.substr(0, width > 3 ? width - 3 : 0) + "...";
  return line;
}

}  // namespace voxel::client
