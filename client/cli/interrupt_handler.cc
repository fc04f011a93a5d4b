#include "client/cli/interrupt_handler.h"

#include <pthread.h>

#include <utility>

#include "io/atomic_file.h"

namespace voxel::client {
namespace {

bool IgnoredAtStart(int signal) {
  struct sigaction action {};
  return sigaction(signal, nullptr, &action) == 0 && action.sa_handler == SIG_IGN;
}

}  // namespace

InterruptHandler::InterruptHandler(SummaryFn summary) : summary_(std::move(summary)) {
  sigemptyset(&signals_);
  for (const int signal : {SIGINT, SIGTERM}) {
    if (IgnoredAtStart(signal)) continue;
    sigaddset(&signals_, signal);
    wake_signal_ = signal;
  }
  if (wake_signal_ == 0) return;
  pthread_sigmask(SIG_BLOCK, &signals_, nullptr);
  thread_ = std::thread([this] { Wait(); });
}

InterruptHandler::~InterruptHandler() {
  if (wake_signal_ == 0) return;
  stopping_ = true;
  pthread_kill(thread_.native_handle(), wake_signal_);
  thread_.join();
}

void InterruptHandler::Wait() {
  int signal = 0;
  if (sigwait(&signals_, &signal) != 0 || stopping_) return;
  const char* name = signal == SIGINT ? "SIGINT" : "SIGTERM";
  io::RemoveTemporariesAndExit(128 + signal, summary_(name));
}

}  // namespace voxel::client
