// ParallelForChunks covers its range once, and LeaveCpu moves a thread off a CPU without
// narrowing where it may run.
#include "gpu/parallel_for.h"

#include <sched.h>

#include <atomic>
#include <vector>

#include <gtest/gtest.h>

namespace voxel::gpu {
namespace {

cpu_set_t Allowed() {
  cpu_set_t set;
  CPU_ZERO(&set);
  EXPECT_EQ(sched_getaffinity(0, sizeof(set), &set), 0);
  return set;
}

TEST(ParallelForTest, EveryIndexOnceForAnyNumberOfThreads) {
  for (unsigned threads : {1u, 2u, 3u, 8u})
    for (size_t n : {size_t(0), size_t(1), size_t(7), size_t(10'000)}) {
      std::vector<std::atomic<int>> seen(n);
      ParallelForChunks(n, threads, 1, [&](size_t chunk, size_t b, size_t e) {
        EXPECT_LT(chunk, threads);
        for (size_t i = b; i < e; ++i) seen[i].fetch_add(1);
      });
      for (size_t i = 0; i < n; ++i) ASSERT_EQ(seen[i].load(), 1) << threads << " " << n << " " << i;
    }
}

TEST(ParallelForTest, LeaveCpuMovesTheThreadAndRestoresItsAllowedCpus) {
  const cpu_set_t allowed = Allowed();
  if (CPU_COUNT(&allowed) < 2) GTEST_SKIP() << "this process may run on one CPU only";
  const int cpu = CurrentCpu();
  ASSERT_GE(cpu, 0);
  LeaveCpu(cpu);
  const int now = CurrentCpu();
  EXPECT_NE(now, cpu);
  EXPECT_TRUE(CPU_ISSET(now, &allowed));
  cpu_set_t after = Allowed();
  EXPECT_TRUE(CPU_EQUAL(&after, &allowed)) << "every CPU allowed before is allowed again";

  // No longer on that CPU: nothing changes.
  LeaveCpu(cpu);
  after = Allowed();
  EXPECT_TRUE(CPU_EQUAL(&after, &allowed));
  LeaveCpu(-1);  // where sched_getcpu cannot answer
  after = Allowed();
  EXPECT_TRUE(CPU_EQUAL(&after, &allowed));
}

}  // namespace
}  // namespace voxel::gpu
