// Shared helpers for ContextPool tests: a job list, a fault-injecting backend wrapper, and the
// "several threads on one pool equal sequential runs" scenario, for both GL and CPU pools.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <future>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"
#include "gpu/context_pool.h"
#include "gpu/slice_backend.h"
#include "tests/gpu/engine_test_util.h"

namespace voxel::gpu::testing {

// Generous: llvmpipe under ASan or TSan is slow; a deadlock still ends the run.
constexpr std::chrono::seconds kJobTimeout{180};

// A test that times out must not go on to destroy a pool that may be deadlocked (the
// destructor would hang instead of failing), so it ends the process.
template <typename T>
T GetOrDie(std::future<T>& future, const std::string& what,
           std::chrono::seconds timeout = kJobTimeout) {
  if (future.wait_for(timeout) != std::future_status::ready) {
    std::fprintf(stderr, "FATAL: %s not answered within %llds (deadlock?)\n", what.c_str(),
                 (long long)timeout.count());
    std::abort();
  }
  return future.get();
}

struct PoolJob {
  std::string name;
  std::shared_ptr<const Mesh> mesh;
  Grid grid;
  VoxelizeOptions options;
};

inline Grid UnitGrid(glm::uvec3 dims) {
  Grid grid;
  grid.dims = dims;
  grid.voxel_size = 1.0;
  return grid;
}

// Different shapes, grids and methods so that jobs sharing a context leave it in different
// states (tile sizes, pass counts, open groups).
inline std::vector<PoolJob> AnalyticPoolJobs() {
  std::vector<PoolJob> jobs;
  auto sphere = std::make_shared<const Mesh>(MakeUvSphere({0.1, -0.2, 0.3}, 1.0, 40, 20));
  jobs.push_back({"sphere", sphere, FitOrDie(*sphere, 48), VoxelizeOptions{}});

  auto torus = std::make_shared<const Mesh>(MakeTorus({0, 0, 0}, 1.0, 0.35, 48, 16));
  VoxelizeOptions traditional;
  traditional.method = Method::kTraditional;
  jobs.push_back({"torus", torus, FitOrDie(*torus, 64), traditional});

  Mesh boxes = MakeBox({1.2, 1.2, 1.2}, {9.7, 9.7, 9.7});
  AppendMesh(boxes, MakeBox({5.2, 5.2, 5.2}, {13.7, 13.7, 13.7}));
  VoxelizeOptions with_surface;
  with_surface.mode = Mode::kSolidAndSurface;
  jobs.push_back({"boxes", std::make_shared<const Mesh>(std::move(boxes)),
                  UnitGrid({16, 16, 16}), with_surface});

  Mesh open = MakeBoxWithoutFace({2.3, 2.3, 2.3}, {10.7, 10.7, 10.7}, BoxFace::kMaxZ);
  VoxelizeOptions axis_y;
  axis_y.method = Method::kAxisY;
  jobs.push_back({"open box", std::make_shared<const Mesh>(std::move(open)),
                  UnitGrid({14, 13, 12}), axis_y});
  return jobs;
}

// Delegates to `inner` but answers RenderPass UNAVAILABLE while *failures_left > 0, as the GL
// path does on GL_OUT_OF_MEMORY or a lost context. Counts the jobs it was asked to Begin.
class FlakyBackend final : public SliceBackend {
 public:
  FlakyBackend(std::unique_ptr<SliceBackend> inner, std::shared_ptr<std::atomic<int>> failures_left,
               std::shared_ptr<std::atomic<int>> begun)
      : inner_(std::move(inner)), failures_left_(std::move(failures_left)), begun_(std::move(begun)) {}

  std::string Name() const override { return "flaky " + inner_->Name(); }
  Status Begin(const PreparedMesh& mesh, const Grid& grid, const PassPlan& plan) override {
    begun_->fetch_add(1);
    return inner_->Begin(mesh, grid, plan);
  }
  Status RenderPass(int axis, uint32_t pass, const PassOutput& out, uint32_t* draws,
                    const CancelToken& cancel) override {
    if (failures_left_->fetch_sub(1) > 0) return Unavailable("injected GL_OUT_OF_MEMORY");
    return inner_->RenderPass(axis, pass, out, draws, cancel);
  }
  Status RenderSurface(BitVolume* surface, const CancelToken& cancel) override {
    return inner_->RenderSurface(surface, cancel);
  }
  double TakeReadbackMs() override { return inner_->TakeReadbackMs(); }

 private:
  std::unique_ptr<SliceBackend> inner_;
  std::shared_ptr<std::atomic<int>> failures_left_;
  std::shared_ptr<std::atomic<int>> begun_;
};

// Runs every job once on `reference` (the sequential oracle, on the calling thread).
inline std::vector<BitVolume> RunSequentially(Voxelizer& reference, const std::vector<PoolJob>& jobs) {
  std::vector<BitVolume> volumes;
  for (const PoolJob& job : jobs) {
    StatusOr<VoxelizeResult> r = reference.Voxelize(*job.mesh, job.grid, job.options, CancelToken());
    EXPECT_TRUE(r.ok()) << job.name << ": " << r.status().ToString();
    volumes.push_back(r.ok() ? std::move(r).value().volume : BitVolume(job.grid.dims));
    EXPECT_GT(volumes.back().Count(), 0u) << job.name;  // an empty oracle would prove nothing
  }
  return volumes;
}

// `threads` client threads each submit every job (in a different rotation) `rounds` times,
// all futures in flight at once, then wait; each result must equal the sequential one.
inline void ExpectConcurrentEqualsSequential(ContextPool& pool, const std::vector<PoolJob>& jobs,
                                             const std::vector<BitVolume>& expected, int threads,
                                             int rounds) {
  struct Outcome {
    size_t job;
    StatusOr<VoxelizeResult> result;
  };
  std::vector<std::vector<Outcome>> outcomes(threads);
  std::vector<std::thread> clients;
  for (int t = 0; t < threads; ++t)
    clients.emplace_back([&, t] {
      std::vector<std::pair<size_t, std::future<StatusOr<VoxelizeResult>>>> futures;
      for (int round = 0; round < rounds; ++round)
        for (size_t i = 0; i < jobs.size(); ++i) {
          const size_t j = (i + t + round) % jobs.size();
          futures.emplace_back(j, pool.Submit(jobs[j].mesh, jobs[j].grid, jobs[j].options));
        }
      for (auto& [j, future] : futures)
        outcomes[t].push_back({j, GetOrDie(future, "client " + std::to_string(t) + " " + jobs[j].name)});
    });
  for (std::thread& c : clients) c.join();

  for (int t = 0; t < threads; ++t) {
    ASSERT_EQ(outcomes[t].size(), size_t(rounds) * jobs.size());
    for (const Outcome& o : outcomes[t]) {
      ASSERT_TRUE(o.result.ok()) << jobs[o.job].name << ": " << o.result.status().ToString();
      const BitVolume& got = o.result.value().volume;
      EXPECT_TRUE(got == expected[o.job])
          << "client " << t << " " << jobs[o.job].name << ": " << got.Count() << " voxels, expected "
          << expected[o.job].Count();
    }
  }
}

}  // namespace voxel::gpu::testing
