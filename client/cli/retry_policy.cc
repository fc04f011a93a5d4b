#include "client/cli/retry_policy.h"

#include <algorithm>
#include <cmath>

namespace voxel::client {

bool IsRetryable(const Status& status) {
  return status.code() == StatusCode::kUnavailable ||
         status.code() == StatusCode::kResourceExhausted;
}

std::chrono::milliseconds BackoffDelay(const RetryPolicy& policy, int retry, std::mt19937_64& rng) {
  const double nominal =
      std::min(double(policy.max_backoff.count()),
               double(policy.initial_backoff.count()) *
                   std::pow(policy.multiplier, double(std::max(retry, 1) - 1)));
  std::uniform_real_distribution<double> spread(1.0 - policy.jitter, 1.0 + policy.jitter);
  return std::chrono::milliseconds(int64_t(std::llround(nominal * spread(rng))));
}

}  // namespace voxel::client
