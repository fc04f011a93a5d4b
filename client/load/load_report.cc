#include "client/load/load_report.h"

#include <cstdio>

#include "common/json_dump.h"

namespace voxel::client {
namespace {

std::string Number(double v) {
  char text[64];
  std::snprintf(text, sizeof text, "%.3f", v);
  return text;
}

}  // namespace

LoadReport SummarizeLoad(const LoadRun& run) {
  LoadReport r;
  r.count = run.calls.size();
  r.duration_s = run.wall_s;
  std::vector<double> latencies;
  uint64_t voxels = 0, upload = 0;
  for (const CallRecord& call : run.calls) {
    latencies.push_back(call.latency_ms);
    ++r.status_codes[StatusCodeName(call.code)];
    upload += call.upload_bytes;
    if (call.code == StatusCode::kOk) {
      voxels += call.voxels;
      ++r.verified;
    }
    if (call.expected != StatusCode::kOk) {
      ++r.invalid_sent;
      if (call.code == call.expected) ++r.invalid_refused;
    }
    if (call.code != call.expected) {
      ++r.errors;
      ++r.error_messages[std::string(StatusCodeName(call.code)) + ": " + call.message +
                         (call.expected == StatusCode::kOk
                              ? ""
                              : std::string(" (expected ") + StatusCodeName(call.expected) + ")")];
    }
  }
  r.error_rate = r.count == 0 ? 0.0 : double(r.errors) / double(r.count);
  if (run.wall_s > 0) {
    r.rps = double(r.count) / run.wall_s;
    r.voxels_per_s = double(voxels) / run.wall_s;
    r.upload_mb_per_s = double(upload) / 1e6 / run.wall_s;
  }
  r.latency = SummarizeLatencies(std::move(latencies));
  return r;
}

std::string FormatText(const LoadReport& r) {
  const LatencySummary& l = r.latency;
  std::string t = "Summary:\n";
  t += "  Count:        " + std::to_string(r.count) + "\n";
  t += "  Errors:       " + std::to_string(r.errors) + " (" + Number(100.0 * r.error_rate) + " %)\n";
  t += "  Verified:     " + std::to_string(r.verified) + " replies (crc32 and solid count)\n";
  if (r.invalid_sent > 0)
    t += "  Invalid:      " + std::to_string(r.invalid_sent) + " sent, " +
         std::to_string(r.invalid_refused) + " refused as expected\n";
  t += "  Duration:     " + Number(r.duration_s) + " s\n";
  t += "  Throughput:   " + Number(r.rps) + " jobs/s, " + Number(r.voxels_per_s / 1e6) +
       " Mvoxels/s, " + Number(r.upload_mb_per_s) + " MB/s uploaded\n";
  t += "  Latency (ms): min " + Number(l.min_ms) + ", mean " + Number(l.mean_ms) + ", p50 " +
       Number(l.p50_ms) + ", p90 " + Number(l.p90_ms) + ", p95 " + Number(l.p95_ms) + ", p99 " +
       Number(l.p99_ms) + ", max " + Number(l.max_ms) + "\n";
  t += "\nLatency histogram (ms):\n";
  size_t most = 1;
  for (const auto& b : l.histogram) most = std::max(most, b.count);
  for (const auto& b : l.histogram) {
    char line[128];
    std::snprintf(line, sizeof line, "  %10.3f [%6zu] |", b.upper_ms, b.count);
    t += line + std::string(b.count * 40 / most, '#') + "\n";
  }
  t += "\nStatus codes:\n";
  for (const auto& [code, n] : r.status_codes) t += "  " + code + ": " + std::to_string(n) + "\n";
  if (!r.error_messages.empty()) {
    t += "\nErrors:\n";
    for (const auto& [message, n] : r.error_messages) t += "  [" + std::to_string(n) + "] " + message + "\n";
  }
  return t;
}

std::string FormatJson(const LoadReport& r) {
  const LatencySummary& l = r.latency;
  nlohmann::ordered_json histogram = nlohmann::ordered_json::array();
  for (const LatencySummary::Bucket& bucket : l.histogram)
    histogram.push_back({{"le_ms", Thousandths(bucket.upper_ms)}, {"count", bucket.count}});
  const nlohmann::ordered_json j = {
      {"count", r.count},
      {"errors", r.errors},
      {"error_rate", Thousandths(r.error_rate)},
      {"verified", r.verified},
      {"invalid", {{"sent", r.invalid_sent}, {"refused_as_expected", r.invalid_refused}}},
      {"duration_s", Thousandths(r.duration_s)},
      {"rps", Thousandths(r.rps)},
      {"voxels_per_s", Thousandths(r.voxels_per_s)},
      {"upload_mb_per_s", Thousandths(r.upload_mb_per_s)},
      {"latency_ms",
       {{"min", Thousandths(l.min_ms)},
        {"mean", Thousandths(l.mean_ms)},
        {"p50", Thousandths(l.p50_ms)},
        {"p90", Thousandths(l.p90_ms)},
        {"p95", Thousandths(l.p95_ms)},
        {"p99", Thousandths(l.p99_ms)},
        {"max", Thousandths(l.max_ms)}}},
      {"histogram", std::move(histogram)},
      {"status_codes", r.status_codes},
      {"error_messages", r.error_messages},
  };
  return DumpJson(j) + "\n";
}

std::string FormatCsv(const LoadReport& r) {
  const LatencySummary& l = r.latency;
  std::string csv =
      "count,errors,error_rate,duration_s,rps,voxels_per_s,upload_mb_per_s,latency_min_ms,"
      "latency_mean_ms,latency_p50_ms,latency_p90_ms,latency_p95_ms,latency_p99_ms,"
      "latency_max_ms,status_codes\n";
  std::string codes;
  for (const auto& [code, n] : r.status_codes) codes += (codes.empty() ? "" : ";") + code + "=" + std::to_string(n);
  csv += std::to_string(r.count) + "," + std::to_string(r.errors) + "," + Number(r.error_rate) + "," +
         Number(r.duration_s) + "," + Number(r.rps) + "," + Number(r.voxels_per_s) + "," +
         Number(r.upload_mb_per_s) + "," + Number(l.min_ms) + "," + Number(l.mean_ms) + "," +
         Number(l.p50_ms) + "," + Number(l.p90_ms) + "," + Number(l.p95_ms) + "," +
         Number(l.p99_ms) + "," + Number(l.max_ms) + "," + codes + "\n";
  return csv;
}

}  // namespace voxel::client
