// When and how soon to try a failed remote job again. A busy server answers RESOURCE_EXHAUSTED
// (queue full) and a restarting or unreachable one UNAVAILABLE: both are worth retrying after a
// pause; anything else (bad input, deadline) would fail the same way again.
#pragma once

#include <chrono>
#include <cstdint>
#include <random>

#include "common/status.h"

namespace voxel::client {

struct RetryPolicy {
  int max_retries = 6;  // attempts after the first
  std::chrono::milliseconds initial_backoff{250};
  std::chrono::milliseconds max_backoff{8000};
  double multiplier = 2.0;
  // The pause is drawn uniformly from [1 - jitter, 1 + jitter] times the nominal one, so that
  // many clients refused at once do not come back at once.
  double jitter = 0.2;
};

bool IsRetryable(const Status& status);

// The pause before retry number `retry` (1 = the first retry).
std::chrono::milliseconds BackoffDelay(const RetryPolicy& policy, int retry, std::mt19937_64& rng);

}  // namespace voxel::client
