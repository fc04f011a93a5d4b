// Splits [0, n) into contiguous chunks over up to `threads` std::threads; fn(begin, end).
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace voxel::gpu {

template <typename Fn>
void ParallelFor(size_t n, unsigned threads, Fn&& fn) {
  const size_t workers = std::max<size_t>(1, std::min<size_t>(threads, n / 64 + 1));
  if (workers == 1) {
    fn(size_t(0), n);
    return;
  }
  std::vector<std::thread> pool;
  const size_t chunk = (n + workers - 1) / workers;
  for (size_t w = 0; w < workers; ++w) {
    const size_t b = w * chunk, e = std::min(n, b + chunk);
    if (b >= e) break;
    pool.emplace_back([&fn, b, e] { fn(b, e); });
  }
  for (std::thread& t : pool) t.join();
}

}  // namespace voxel::gpu
