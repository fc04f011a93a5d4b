// The report of a load run, as text (for people), JSON (for scripts: keys count, errors,
// error_rate, verified, invalid {sent, refused_as_expected}, rps, latency_ms {min, mean, p50, p90, p95, p99, max}, histogram, status_codes,
// error_messages, voxels_per_s, upload_mb_per_s, duration_s) or CSV (one header and one row).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "client/load/latency_stats.h"
#include "client/load/load_generator.h"

namespace voxel::client {

struct LoadReport {
  uint64_t count = 0;
  uint64_t errors = 0;          // calls whose status was not the expected one
  uint64_t verified = 0;        // OK replies, each checked against its summary (crc32, count)
  uint64_t invalid_sent = 0;    // requests sent to be refused
  uint64_t invalid_refused = 0;  // ... and refused with the expected code
  double error_rate = 0.0;
  double duration_s = 0.0;
  double rps = 0.0;  // calls ended per second of the run
  double voxels_per_s = 0.0;
  double upload_mb_per_s = 0.0;
  LatencySummary latency;  // of every call, failed ones included (ghz does the same)
  std::map<std::string, uint64_t> status_codes;    // "OK", "RESOURCE_EXHAUSTED", ...
  std::map<std::string, uint64_t> error_messages;  // "CODE: message" -> count, errors only
};

LoadReport SummarizeLoad(const LoadRun& run);

std::string FormatText(const LoadReport& report);
std::string FormatJson(const LoadReport& report);
std::string FormatCsv(const LoadReport& report);

}  // namespace voxel::client
