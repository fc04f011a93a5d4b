#include "client/load/latency_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace voxel::client {
namespace {

// Nearest-rank percentile: the smallest value with at least p% of the values at or below it.
double Percentile(const std::vector<double>& sorted, double p) {
  const size_t rank = size_t(std::ceil(p / 100.0 * double(sorted.size())));
  return sorted[std::clamp<size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

LatencySummary SummarizeLatencies(std::vector<double> latencies_ms, size_t buckets) {
  LatencySummary s;
  if (latencies_ms.empty()) return s;
  std::sort(latencies_ms.begin(), latencies_ms.end());
  s.count = latencies_ms.size();
  s.min_ms = latencies_ms.front();
  s.max_ms = latencies_ms.back();
  s.mean_ms = std::accumulate(latencies_ms.begin(), latencies_ms.end(), 0.0) / double(s.count);
  s.p50_ms = Percentile(latencies_ms, 50);
  s.p90_ms = Percentile(latencies_ms, 90);
  s.p95_ms = Percentile(latencies_ms, 95);
  s.p99_ms = Percentile(latencies_ms, 99);
  if (buckets == 0) return s;
  const double width = (s.max_ms - s.min_ms) / double(buckets);
  size_t begin = 0;
  for (size_t b = 0; b < buckets; ++b) {
    const double upper = b + 1 == buckets ? s.max_ms : s.min_ms + width * double(b + 1);
    const size_t end = b + 1 == buckets
                           ? latencies_ms.size()
                           : size_t(std::upper_bound(latencies_ms.begin() + begin, latencies_ms.end(), upper) -
                                    latencies_ms.begin());
    s.histogram.push_back({upper, end - begin});
    begin = end;
  }
  return s;
}

}  // namespace voxel::client
