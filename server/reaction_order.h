// Makes gRPC's ordering of a reactor's reactions visible to ThreadSanitizer.
//
// gRPC runs a callback reactor's reactions one after another (one read or write in flight, each
// next one started from the previous one's completion, OnDone last) but may run each on another
// thread, and it orders them through code TSan cannot see (Debian's gRPC is not instrumented).
// Every reaction that relies on that order calls Step() first, and again just before it hands
// the call back to gRPC (StartRead, StartWrite, Finish): an acquire-release step on one atomic,
// which costs nothing measurable and gives TSan the happens-before edge that gRPC's own
// synchronization provides. OnCancel, the one reaction gRPC runs concurrently with
// the others, must NOT use it, so TSan still checks everything it touches.
#pragma once

#include <atomic>
#include <cstdint>

namespace voxel::server {

class ReactionOrder {
 public:
  void Step() { step_.fetch_add(1, std::memory_order_acq_rel); }

 private:
  std::atomic<uint64_t> step_{0};
};

}  // namespace voxel::server
