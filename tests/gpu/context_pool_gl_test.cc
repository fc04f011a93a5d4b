// ContextPool on real GL contexts: each worker's context lives on its own thread, so several
// clients sharing a 2-context pool must get exactly what one context gives run by run, and a
// context torn down and rebuilt on its worker must work as a fresh one does.
#include "gpu/context_pool.h"

#include <atomic>
#include <chrono>
#include <future>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

#include "io/mesh_loading.h"
#include "gpu/gl/egl_display.h"
#include "gpu/gl/gl_slice_backend.h"
#include "tests/gpu/context_pool_test_util.h"
#include "tests/support/test_egl_device.h"

namespace voxel::gpu {
namespace {

using namespace std::chrono_literals;
using testing::FlakyBackend;
using testing::GetOrDie;
using testing::PoolJob;

ContextPoolOptions GlPool(size_t workers) {
  ContextPoolOptions options;
  options.workers = workers;
  options.backend.kind = BackendKind::kGl;
  options.backend.egl_device = TestEglDevice();
  return options;
}

class ContextPoolGlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // The sequential oracle: one more GL context, on the test's own thread.
    BackendOptions gl;
    gl.kind = BackendKind::kGl;
    gl.egl_device = TestEglDevice();
    StatusOr<std::unique_ptr<SliceBackend>> backend = CreateBackend(gl);
    if (!backend.ok()) GTEST_SKIP() << "no EGL device: " << backend.status().ToString();
    reference_ = std::make_unique<Voxelizer>(std::move(backend).value());
  }

  std::unique_ptr<ContextPool> CreateOrSkip(const ContextPoolOptions& options) {
    StatusOr<std::unique_ptr<ContextPool>> pool = ContextPool::Create(options);
    EXPECT_TRUE(pool.ok()) << pool.status().ToString();  // the oracle's context was possible
    return pool.ok() ? std::move(pool).value() : nullptr;
  }

  std::unique_ptr<Voxelizer> reference_;
};

TEST_F(ContextPoolGlTest, ConcurrencyFourThreadsOnATwoContextPoolEqualSequentialRuns) {
  std::unique_ptr<ContextPool> pool = CreateOrSkip(GlPool(2));
  ASSERT_TRUE(pool);
  for (const std::string& name : pool->Renderers()) EXPECT_EQ(name.rfind("gl: ", 0), 0u) << name;

  std::vector<PoolJob> jobs = testing::AnalyticPoolJobs();
  StatusOr<Mesh> teapot = io::LoadMesh(std::string(VOXEL_TEST_DATA) + "/teapot.obj");
  ASSERT_TRUE(teapot.ok()) << teapot.status().ToString();
  auto teapot_mesh = std::make_shared<const Mesh>(std::move(teapot).value());
  jobs.push_back({"teapot", teapot_mesh, testing::FitOrDie(*teapot_mesh, 64), VoxelizeOptions{}});

  const std::vector<BitVolume> expected = testing::RunSequentially(*reference_, jobs);
  testing::ExpectConcurrentEqualsSequential(*pool, jobs, expected, /*threads=*/4, /*rounds=*/3);
  EXPECT_EQ(pool->rebuilds(), 0u);
}

TEST_F(ContextPoolGlTest, UnavailableJobRebuildsTheContextAndTheNextJobMatches) {
  auto failures_left = std::make_shared<std::atomic<int>>(1);
  auto begun = std::make_shared<std::atomic<int>>(0);
  ContextPoolOptions options;
  options.workers = 1;
  options.make_backend = [=]() -> StatusOr<std::unique_ptr<SliceBackend>> {
    BackendOptions gl;
    gl.kind = BackendKind::kGl;
    gl.egl_device = TestEglDevice();
    ASSIGN_OR_RETURN(std::unique_ptr<SliceBackend> inner, CreateBackend(gl));
    return std::unique_ptr<SliceBackend>(
        std::make_unique<FlakyBackend>(std::move(inner), failures_left, begun));
  };
  std::unique_ptr<ContextPool> pool = CreateOrSkip(options);
  ASSERT_TRUE(pool);
  ASSERT_EQ(pool->Renderers().size(), 1u);
  EXPECT_EQ(pool->Renderers()[0].rfind("flaky gl: ", 0), 0u) << pool->Renderers()[0];

  const PoolJob job = testing::AnalyticPoolJobs()[1];
  auto failed = pool->Submit(job.mesh, job.grid, job.options);
  EXPECT_EQ(GetOrDie(failed, "failing job").status().code(), StatusCode::kUnavailable);
  auto next = pool->Submit(job.mesh, job.grid, job.options);
  StatusOr<VoxelizeResult> r = GetOrDie(next, "job on the rebuilt context");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->volume == testing::RunSequentially(*reference_, {job})[0]);
  EXPECT_EQ(pool->rebuilds(), 1u);
  EXPECT_EQ(begun->load(), 2);
}

TEST_F(ContextPoolGlTest, CancelledAndExpiredTokensAreAnsweredWithoutRunning) {
  std::unique_ptr<ContextPool> pool = CreateOrSkip(GlPool(1));
  ASSERT_TRUE(pool);
  const PoolJob job = testing::AnalyticPoolJobs()[0];
  auto cancelled = std::make_shared<CancelToken>();
  cancelled->Cancel();
  auto expired = std::make_shared<CancelToken>(std::chrono::steady_clock::now() - 1s);
  auto ran = std::make_shared<std::atomic<bool>>(false);

  auto a = pool->Submit(job.mesh, job.grid, job.options, cancelled);
  auto b = pool->Submit(job.mesh, job.grid, job.options, expired);
  auto c = pool->Lease([ran](Voxelizer&) { ran->store(true); return Status::Ok(); }, cancelled);
  EXPECT_EQ(GetOrDie(a, "cancelled job").status().code(), StatusCode::kCancelled);
  EXPECT_EQ(GetOrDie(b, "expired job").status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_EQ(GetOrDie(c, "cancelled lease").code(), StatusCode::kCancelled);
  EXPECT_FALSE(ran->load());
}

TEST_F(ContextPoolGlTest, DestroyingThePoolWithQueuedJobsEndsEveryFuture) {
  std::unique_ptr<ContextPool> pool = CreateOrSkip(GlPool(2));
  ASSERT_TRUE(pool);
  const PoolJob job = testing::AnalyticPoolJobs()[1];
  std::vector<std::future<StatusOr<VoxelizeResult>>> futures;
  for (int i = 0; i < 24; ++i) futures.push_back(pool->Submit(job.mesh, job.grid, job.options));

  std::promise<void> destroyed;
  std::future<void> destroyed_future = destroyed.get_future();
  std::thread destroyer([&pool, &destroyed] {
    pool.reset();  // each worker destroys its context on its own thread
    destroyed.set_value();
  });
  GetOrDie(destroyed_future, "pool destructor", 60s);
  destroyer.join();
  int ok = 0, cancelled = 0;
  for (size_t i = 0; i < futures.size(); ++i) {
    // Ready already: the destructor answers or finishes every job before it returns.
    ASSERT_EQ(futures[i].wait_for(0s), std::future_status::ready) << i;
    StatusOr<VoxelizeResult> r = futures[i].get();
    if (r.ok()) {
      ++ok;
    } else {
      EXPECT_EQ(r.status().code(), StatusCode::kCancelled) << r.status().ToString();
      ++cancelled;
    }
  }
  std::printf("[ shutdown ] %d finished, %d cancelled\n", ok, cancelled);
}

// "all" spreads the workers over the hardware devices, or over the software device where there
// is none (on CI: both workers on llvmpipe's one device). Two leases that wait for each other can
// only meet on two different workers, so both workers run a job.
TEST_F(ContextPoolGlTest, EglDeviceAllPutsEveryWorkerOnADeviceAndEveryWorkerRunsJobs) {
  ContextPoolOptions options = GlPool(2);
  options.backend.egl_device = "all";
  StatusOr<std::vector<BackendOptions>> spread = WorkerBackendOptions(options.backend, 2);
  ASSERT_TRUE(spread.ok()) << spread.status().ToString();
  std::unique_ptr<ContextPool> pool = CreateOrSkip(options);
  ASSERT_TRUE(pool);

  auto arrived = std::make_shared<std::atomic<int>>(0);
  auto meet = [arrived](Voxelizer&) -> Status {
    arrived->fetch_add(1);
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    while (arrived->load() < 2) {
      if (std::chrono::steady_clock::now() > deadline) return DeadlineExceeded("the other lease never ran");
      std::this_thread::sleep_for(1ms);
    }
    return Status::Ok();
  };
  auto a = pool->Lease(meet);
  auto b = pool->Lease(meet);
  EXPECT_TRUE(GetOrDie(a, "first lease", 60s).ok());
  EXPECT_TRUE(GetOrDie(b, "second lease", 60s).ok());

  const std::vector<ContextPool::WorkerInfo> workers = pool->WorkerInfos();
  ASSERT_EQ(workers.size(), 2u);
  for (size_t i = 0; i < workers.size(); ++i) {
    EXPECT_EQ(workers[i].jobs, 1u) << i;
    const std::string device = " [egl device " + (*spread)[i].egl_device + "]";
    EXPECT_EQ(workers[i].renderer.rfind("gl: ", 0), 0u) << workers[i].renderer;
    EXPECT_NE(workers[i].renderer.find(device), std::string::npos) << workers[i].renderer;
  }

  // And the voxels are those of one context.
  const PoolJob job = testing::AnalyticPoolJobs()[0];
  testing::ExpectConcurrentEqualsSequential(*pool, {job}, testing::RunSequentially(*reference_, {job}),
                                            /*threads=*/2, /*rounds=*/2);
}

TEST_F(ContextPoolGlTest, DeviceListNamingAMissingDeviceFailsBeforeAnyWorkerStarts) {
  StatusOr<std::vector<EglDeviceInfo>> devices = ListEglDevices();
  ASSERT_TRUE(devices.ok()) << devices.status().ToString();  // the oracle's context was possible
  const std::string missing = std::to_string(devices->size());
  ContextPoolOptions options = GlPool(2);
  options.backend.egl_device = "0," + missing;
  StatusOr<std::unique_ptr<ContextPool>> pool = ContextPool::Create(options);
  ASSERT_FALSE(pool.ok());
  EXPECT_EQ(pool.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(pool.status().message().find("egl_device: device " + missing + " in '0," + missing +
                                         "' is out of range"),
            std::string::npos)
      << pool.status().ToString();
}

}  // namespace
}  // namespace voxel::gpu
