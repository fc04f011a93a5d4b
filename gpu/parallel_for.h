// Splits [0, n) into contiguous chunks over up to `threads` std::threads.
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace voxel::gpu {

// fn(chunk, begin, end) for at most `threads` chunks of at least `min_chunk` items (fewer
// chunks when n is small); chunk < threads, so callers can size per-chunk outputs by threads.
template <typename Fn>
void ParallelForChunks(size_t n, unsigned threads, size_t min_chunk, Fn&& fn) {
  const size_t chunks =
      std::max<size_t>(1, std::min<size_t>(threads, n / std::max<size_t>(1, min_chunk)));
  if (chunks == 1) {
    fn(size_t(0), size_t(0), n);
    return;
  }
  std::vector<std::thread> pool;
  const size_t size = (n + chunks - 1) / chunks;
  for (size_t c = 0; c < chunks; ++c) {
    const size_t b = c * size, e = std::min(n, b + size);
    if (b >= e) break;
    pool.emplace_back([&fn, c, b, e] { fn(c, b, e); });
  }
  for (std::thread& t : pool) t.join();
}

// fn(begin, end) over chunks of about n / threads (one thread when n < 64).
template <typename Fn>
void ParallelFor(size_t n, unsigned threads, Fn&& fn) {
  const unsigned workers = unsigned(std::max<size_t>(1, std::min<size_t>(threads, n / 64 + 1)));
  ParallelForChunks(n, workers, 1, [&fn](size_t, size_t b, size_t e) { fn(b, e); });
}

}  // namespace voxel::gpu
