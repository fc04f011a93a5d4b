// SIGINT and SIGTERM for a run that writes through io::AtomicFile. The default action would kill
// the process mid-write and leave its temporaries (up to a whole volume each); instead a thread
// takes the signal with sigwait(), removes them and ends the process with 128 + the signal's
// number (130, 143: what a shell reports for a process the signal killed). A thread, because
// the removal takes a mutex and allocates, which an asynchronous signal handler must not.
#pragma once

#include <signal.h>

#include <atomic>
#include <functional>
#include <string>
#include <thread>

namespace voxel::client {

class InterruptHandler {
 public:
  // What to print on stderr, given the signal's name ("SIGINT"); one line, newline included.
  // Called on the handler's thread while the workers go on, so it may only read state that is
  // safe to read concurrently (atomics).
  using SummaryFn = std::function<std::string(const char* signal_name)>;

  // Blocks SIGINT and SIGTERM in the calling thread, which every thread started later inherits,
  // and starts the thread that waits for them. Construct it before the process starts any other
  // thread (gRPC, the engine, batch workers): one started earlier would still take the default
  // action. A signal ignored at start stays ignored (a script's `voxelize ... &` ignores SIGINT,
  // so that a Ctrl-C meant for the script does not reach it).
  explicit InterruptHandler(SummaryFn summary);
  // Stops and joins the thread. The signals stay blocked: one arriving from here on is left
  // pending and the process ends as it would have without it.
  ~InterruptHandler();
  InterruptHandler(const InterruptHandler&) = delete;
  InterruptHandler& operator=(const InterruptHandler&) = delete;

 private:
  void Wait();

  SummaryFn summary_;
  sigset_t signals_;  // the ones taken here: SIGINT and SIGTERM unless ignored at start
  int wake_signal_ = 0;  // one of signals_, sent to the thread to stop it; 0: no thread
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

}  // namespace voxel::client
