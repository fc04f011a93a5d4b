// The load generator behind `voxelize-load`: runs Voxelize calls against one or more targets,
// closed loop (each of `concurrency` workers starts its next call when the last one ends) or
// open loop (calls started at `rps` per second, at most `concurrency` in flight), and records
// every call. Every reply is verified by the client library (solid count and crc32 against
// the server's summary); a mismatch is an INTERNAL error in the record. Calls may mix in
// requests the server must refuse (LoadPlan::invalid_fraction).
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "client/lib/channel_security.h"
#include "client/lib/job_settings.h"
#include "common/status.h"

namespace voxel::client {

struct LoadTestMesh {
  std::string name;
  std::string draco;  // the upload
};

struct LoadPlan {
  std::vector<std::string> targets;  // gRPC targets; calls rotate over them
  unsigned concurrency = 4;
  unsigned connections = 1;          // channels (TCP connections) per target
  uint64_t total = 0;                // calls to make; 0: run for `duration`
  std::chrono::milliseconds duration{0};
  double rps = 0.0;                  // open loop; 0: closed loop
  std::vector<uint32_t> resolutions{128};  // calls rotate over them
  std::chrono::milliseconds deadline{0};   // per call; 0: none
  JobSettings job;                   // resolution is taken from `resolutions`
  ClientCredentials credentials;     // TLS and bearer token; default plaintext
  // This fraction of the calls, spread evenly, sends a request the server must refuse
  // (invalid_requests.h), rotating over the kinds; its expected code is recorded.
  double invalid_fraction = 0.0;
};

struct CallRecord {
  double latency_ms = 0.0;
  StatusCode code = StatusCode::kOk;
  StatusCode expected = StatusCode::kOk;  // not OK: an invalid request, sent on purpose
  std::string message;     // errors only
  uint64_t voxels = 0;     // grid voxels of a successful call
  uint64_t solid = 0;
  uint64_t upload_bytes = 0;
};

struct LoadRun {
  std::vector<CallRecord> calls;  // in the order they ended
  double wall_s = 0.0;
};

// Each call takes the next mesh and the next resolution, round robin.
LoadRun RunLoad(const LoadPlan& plan, const std::vector<LoadTestMesh>& meshes);

}  // namespace voxel::client
