// What every call shares. The Server owns all of it and outlives every call (its Shutdown
// waits for the last call's OnDone before anything here is destroyed); calls hold pointers.
#pragma once

#include <chrono>

#include "gpu/context_pool.h"
#include "gpu/job_memory.h"
#include "server/bearer_tokens.h"
#include "server/call_registry.h"
#include "server/decode_executor.h"
#include "server/job_queue.h"
#include "server/mesh_decoding.h"
#include "server/metrics.h"
#include "server/outcome_counters.h"
#include "server/request_validation.h"
#include "server/slab_stream.h"
#include "server/upload_watchdog.h"

namespace voxel::server {

struct ServiceState {
  RequestLimits request_limits;
  MeshLimits mesh_limits;
  uint64_t max_upload_bytes = 0;
  SlabStreamLimits stream_limits;  // reply messages, buffer and stall bound (slab_stream.h)
  std::chrono::milliseconds max_call_time{std::chrono::hours(1)};  // --max-call-ms
  uint64_t worker_kept_bytes = 0;  // a worker trims what it keeps to this after each job
  gpu::EngineMemory engine_memory;  // which memory model admission applies (gpu/job_memory.h)
  gpu::ContextPool* pool = nullptr;
  JobQueue* queue = nullptr;
  CallRegistry* calls = nullptr;
  UploadWatchdog* uploads = nullptr;         // null: uploads may idle without bound
  DecodeExecutor* decoders = nullptr;        // null: decode on the reaction's thread (tests)
  OutcomeCounters* outcomes = nullptr;       // Voxelize calls
  OutcomeCounters* info_outcomes = nullptr;  // GetServerInfo calls
  const BearerTokens* tokens = nullptr;      // null without --auth-token-file: no check
  ServerMetrics* metrics = nullptr;  // null without --metrics-listen
  std::chrono::steady_clock::time_point started;
};

}  // namespace voxel::server
