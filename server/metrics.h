// Prometheus metrics, served as text on --metrics-listen (prometheus-cpp, Debian's
// prometheus-cpp-dev). Counts the server already keeps (outcomes, queue, context rebuilds,
// workers per device and each worker's jobs) are read at scrape time; latencies and voxels are
// recorded as calls end.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <grpcpp/support/status_code_enum.h>

#include "common/status.h"
#include "gpu/context_pool.h"
#include "server/job_queue.h"
#include "server/outcome_counters.h"

namespace prometheus {
class Exposer;
class Registry;
template <typename T>
class Family;
class Histogram;
class Counter;
}  // namespace prometheus

namespace voxel::server {

class ServerMetrics {
 public:
  // Serves http://<listen>/metrics ("host:port"; port 0 picks one). The sources must outlive
  // this object. Errors: UNAVAILABLE when the address cannot be bound.
  static StatusOr<std::unique_ptr<ServerMetrics>> Start(const std::string& listen,
                                                       const OutcomeCounters* voxelize_outcomes,
                                                       const OutcomeCounters* info_outcomes,
                                                       const JobQueue* queue,
                                                       const gpu::ContextPool* pool);
  ~ServerMetrics();

  int port() const { return port_; }

  // Thread-safe; called by each Voxelize call as it ends.
  void ObserveQueueWait(double seconds);
  void ObserveCall(grpc::StatusCode code, double seconds, uint64_t voxels);

 private:
  ServerMetrics() = default;
  class Snapshot;  // the scrape-time values

  std::shared_ptr<prometheus::Registry> registry_;
  std::shared_ptr<Snapshot> snapshot_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  prometheus::Histogram* queue_wait_ = nullptr;
  prometheus::Family<prometheus::Histogram>* call_seconds_ = nullptr;
  prometheus::Counter* voxels_ = nullptr;
  int port_ = 0;
};

}  // namespace voxel::server
