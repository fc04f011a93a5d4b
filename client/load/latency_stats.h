// Latencies of a load run: percentiles (nearest rank) and a histogram in the style of ghz/hey:
// ten buckets from the fastest to the slowest call, each with its count.
#pragma once

#include <cstddef>
#include <vector>

namespace voxel::client {

struct LatencySummary {
  size_t count = 0;
  double min_ms = 0, mean_ms = 0, p50_ms = 0, p90_ms = 0, p95_ms = 0, p99_ms = 0, max_ms = 0;
  struct Bucket {
    double upper_ms;  // calls with latency <= upper_ms (and above the previous bucket's)
    size_t count;
  };
  std::vector<Bucket> histogram;
};

// `latencies_ms` in any order; an empty input gives an all-zero summary without buckets.
LatencySummary SummarizeLatencies(std::vector<double> latencies_ms, size_t buckets = 10);

}  // namespace voxel::client
