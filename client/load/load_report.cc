#include "client/load/load_report.h"

#include <cstdio>

#include "client/cli/json_text.h"

namespace voxel::client {
namespace {

std::string Number(double v) {
  char text[64];
  std::snprintf(text, sizeof text, "%.3f", v);
  return text;
}

std::string JsonCounts(const std::map<std::string, uint64_t>& counts) {
  std::string out = "{";
  for (const auto& [key, n] : counts) out += (out.size() > 1 ? "," : "") + JsonString(key) + ":" + std::to_string(n);
  return out + "}";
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
  std::string j = "{\"count\":" + std::to_string(r.count);
  j += ",\"errors\":" + std::to_string(r.errors);
  j += ",\"error_rate\":" + Number(r.error_rate);
  j += ",\"verified\":" + std::to_string(r.verified);
  j += ",\"invalid\":{\"sent\":" + std::to_string(r.invalid_sent) +
       ",\"refused_as_expected\":" + std::to_string(r.invalid_refused) + "}";
  j += ",\"duration_s\":" + Number(r.duration_s);
  j += ",\"rps\":" + Number(r.rps);
  j += ",\"voxels_per_s\":" + Number(r.voxels_per_s);
  j += ",\"upload_mb_per_s\":" + Number(r.upload_mb_per_s);
  j += ",\"latency_ms\":{\"min\":" + Number(l.min_ms) + ",\"mean\":" + Number(l.mean_ms) +
       ",\"p50\":" + Number(l.p50_ms) + ",\"p90\":" + Number(l.p90_ms) + ",\"p95\":" +
       Number(l.p95_ms) + ",\"p99\":" + Number(l.p99_ms) + ",\"max\":" + Number(l.max_ms) + "}";
  j += ",\"histogram\":[";
  for (size_t i = 0; i < l.histogram.size(); ++i) {
    j += std::string(i ? "," : "") + "{\"le_ms\":" + Number(l.histogram[i].upper_ms) +
         ",\"count\":" + std::to_string(l.histogram[i].count) + "}";
  }
  j += "],\"status_codes\":" + JsonCounts(r.status_codes);
  j += ",\"error_messages\":" + JsonCounts(r.error_messages) + "}";
  return j + "\n";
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
