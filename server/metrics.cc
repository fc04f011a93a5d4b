#include "server/metrics.h"

#include <exception>
#include <map>
#include <vector>

#include <prometheus/collectable.h>
#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/histogram.h>
#include <prometheus/metric_family.h>
#include <prometheus/registry.h>

namespace voxel::server {
namespace {

// 5 ms .. ~80 s: a small job through a busy queue to a 1024^3 job on llvmpipe.
const prometheus::Histogram::BucketBoundaries& LatencyBuckets() {
  static const auto* buckets = new prometheus::Histogram::BucketBoundaries{
      0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 20, 40, 80};
  return *buckets;
}

prometheus::MetricFamily Family(const std::string& name, const std::string& help,
                                prometheus::MetricType type) {
  prometheus::MetricFamily family;
  family.name = name;
  family.help = help;
  family.type = type;
  return family;
}

}  // namespace

class ServerMetrics::Snapshot : public prometheus::Collectable {
 public:
  Snapshot(const OutcomeCounters* voxelize, const OutcomeCounters* info, const JobQueue* queue,
           const gpu::ContextPool* pool)
      : outcomes_{{{"Voxelize", voxelize}, {"GetServerInfo", info}}}, queue_(queue), pool_(pool) {}

  std::vector<prometheus::MetricFamily> Collect() const override {
    std::vector<prometheus::MetricFamily> out;
    prometheus::MetricFamily requests = Family(
        "voxelizer_requests_total", "Finished calls by method and gRPC status code.",
        prometheus::MetricType::Counter);
    for (const auto& [method, counters] : outcomes_)
      for (const auto& [code, n] : counters->Snapshot()) {
        prometheus::ClientMetric m;
        m.label = {{"code", code}, {"method", method}};
        m.counter.value = double(n);
        requests.metric.push_back(m);
      }
    out.push_back(requests);
    auto gauge = [&](const std::string& name, const std::string& help, double value) {
      prometheus::MetricFamily f = Family(name, help, prometheus::MetricType::Gauge);
      prometheus::ClientMetric m;
      m.gauge.value = value;
      f.metric.push_back(m);
      out.push_back(f);
    };
    gauge("voxelizer_queue_depth", "Admitted jobs waiting for a worker.", double(queue_->queued()));
    gauge("voxelizer_jobs_running", "Jobs on a worker now.", double(queue_->running()));
    gauge("voxelizer_memory_reserved_bytes",
          "Estimated bytes that admitted jobs and arriving uploads hold in the memory budget.",
          double(queue_->reserved_bytes()));
    prometheus::MetricFamily rebuilds = Family(
        "voxelizer_context_restarts_total", "Worker GPU contexts rebuilt after a failure.",
        prometheus::MetricType::Counter);
    prometheus::ClientMetric m;
    m.counter.value = double(pool_->rebuilds());
    rebuilds.metric.push_back(m);
    out.push_back(rebuilds);
    AddWorkerFamilies(&out);
    return out;
  }

 private:
  // Workers per device and each worker's jobs, labelled with its device: the backend's name
  // ("gl: <GL_RENDERER> [egl device N]" or "cpu"), "unavailable" while it has none.
  void AddWorkerFamilies(std::vector<prometheus::MetricFamily>* out) const {
    prometheus::MetricFamily workers =
        Family("voxelizer_workers", "Workers by device.", prometheus::MetricType::Gauge);
    prometheus::MetricFamily jobs =
        Family("voxelizer_worker_jobs_total", "Jobs each worker has taken from the queue.",
               prometheus::MetricType::Counter);
    std::map<std::string, int> per_device;
    const std::vector<gpu::ContextPool::WorkerInfo> infos = pool_->WorkerInfos();
    for (size_t i = 0; i < infos.size(); ++i) {
      const std::string& renderer = infos[i].renderer;
      const std::string device = renderer.rfind("unavailable", 0) == 0 ? "unavailable" : renderer;
      ++per_device[device];
      prometheus::ClientMetric m;
      m.label = {{"device", device}, {"worker", std::to_string(i)}};
      m.counter.value = double(infos[i].jobs);
      jobs.metric.push_back(m);
    }
    for (const auto& [device, n] : per_device) {
      prometheus::ClientMetric m;
      m.label = {{"device", device}};
      m.gauge.value = double(n);
      workers.metric.push_back(m);
    }
    out->push_back(workers);
    out->push_back(jobs);
  }

  const std::vector<std::pair<std::string, const OutcomeCounters*>> outcomes_;  // by method
  const JobQueue* queue_;
  const gpu::ContextPool* pool_;
};

StatusOr<std::unique_ptr<ServerMetrics>> ServerMetrics::Start(const std::string& listen,
                                                             const OutcomeCounters* voxelize_outcomes,
                                                             const OutcomeCounters* info_outcomes,
                                                             const JobQueue* queue,
                                                             const gpu::ContextPool* pool) {
  std::unique_ptr<ServerMetrics> metrics(new ServerMetrics());
  metrics->registry_ = std::make_shared<prometheus::Registry>();
  metrics->snapshot_ = std::make_shared<Snapshot>(voxelize_outcomes, info_outcomes, queue, pool);
  metrics->queue_wait_ = &prometheus::BuildHistogram()
                              .Name("voxelizer_queue_wait_seconds")
                              .Help("Time admitted jobs waited for a worker.")
                              .Register(*metrics->registry_)
                              .Add({}, LatencyBuckets());
  metrics->call_seconds_ = &prometheus::BuildHistogram()
                                .Name("voxelizer_call_duration_seconds")
                                .Help("Voxelize calls from start to end, by gRPC status code.")
                                .Register(*metrics->registry_);
  metrics->voxels_ = &prometheus::BuildCounter()
                          .Name("voxelizer_voxels_total")
                          .Help("Grid voxels of the volumes streamed to clients.")
                          .Register(*metrics->registry_)
                          .Add({});
  try {
    // CivetWeb throws when it cannot bind.
    metrics->exposer_ = std::make_unique<prometheus::Exposer>(listen, 2);
  } catch (const std::exception& e) {
    return Unavailable("--metrics-listen " + listen + ": " + e.what());
  }
  metrics->exposer_->RegisterCollectable(metrics->registry_);
  metrics->exposer_->RegisterCollectable(metrics->snapshot_);
  const std::vector<int> ports = metrics->exposer_->GetListeningPorts();
  metrics->port_ = ports.empty() ? 0 : ports.front();
  return metrics;
}

ServerMetrics::~ServerMetrics() = default;

void ServerMetrics::ObserveQueueWait(double seconds) { queue_wait_->Observe(seconds); }

void ServerMetrics::ObserveCall(grpc::StatusCode code, double seconds, uint64_t voxels) {
  call_seconds_->Add({{"code", GrpcCodeName(code)}}, LatencyBuckets()).Observe(seconds);
  if (voxels > 0) voxels_->Increment(double(voxels));
}

}  // namespace voxel::server
