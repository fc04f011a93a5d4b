// ContextPool behaviour on the CPU backend, so it runs (and runs under TSan) without EGL:
// concurrency, rebuild after UNAVAILABLE, cancellation and deadlines at pickup, shutdown.
#include "gpu/context_pool.h"

#include <atomic>
#include <chrono>
#include <future>
#include <memory>
#include <stdexcept>
#include <thread>

#include <gtest/gtest.h>

#include "gpu/cpu/cpu_slice_backend.h"
#include "tests/gpu/context_pool_test_util.h"

namespace voxel::gpu {
namespace {

using namespace std::chrono_literals;
using testing::AnalyticPoolJobs;
using testing::FlakyBackend;
using testing::GetOrDie;
using testing::PoolJob;

ContextPoolOptions CpuPool(size_t workers) {
  ContextPoolOptions options;
  options.workers = workers;
  options.backend.kind = BackendKind::kCpu;
  options.backend.cpu_threads = 1;  // parallelism comes from the workers
  return options;
}

std::unique_ptr<ContextPool> CreateOrDie(const ContextPoolOptions& options) {
  StatusOr<std::unique_ptr<ContextPool>> pool = ContextPool::Create(options);
  EXPECT_TRUE(pool.ok()) << pool.status().ToString();
  return pool.ok() ? std::move(pool).value() : nullptr;
}

// Holds a one-worker pool's only worker until Release(), so later jobs stay queued.
class Blocker {
 public:
  explicit Blocker(ContextPool& pool) {
    std::shared_future<void> gate = gate_.get_future().share();
    auto running = std::make_shared<std::promise<void>>();
    std::future<void> started = running->get_future();
    done_ = pool.Lease([gate, running](Voxelizer&) {
      running->set_value();
      return gate.wait_for(testing::kJobTimeout) == std::future_status::ready
                 ? Status::Ok()
                 : Internal("blocker never released");
    });
    // Only once the worker holds the blocker are later submissions known to be queued.
    EXPECT_EQ(started.wait_for(testing::kJobTimeout), std::future_status::ready);
  }
  Status Release() {
    gate_.set_value();
    return GetOrDie(done_, "blocker");
  }

 private:
  std::promise<void> gate_;
  std::future<Status> done_;
};

TEST(ContextPoolTest, ConcurrencyFourThreadsOnTwoCpuWorkersEqualSequentialRuns) {
  std::unique_ptr<ContextPool> pool = CreateOrDie(CpuPool(2));
  ASSERT_TRUE(pool);
  EXPECT_EQ(pool->Renderers(), (std::vector<std::string>{"cpu", "cpu"}));
  const std::vector<PoolJob> jobs = AnalyticPoolJobs();
  Voxelizer reference(std::make_unique<CpuSliceBackend>(1));
  const std::vector<BitVolume> expected = testing::RunSequentially(reference, jobs);
  testing::ExpectConcurrentEqualsSequential(*pool, jobs, expected, /*threads=*/4, /*rounds=*/3);
  EXPECT_EQ(pool->rebuilds(), 0u);
}

TEST(ContextPoolTest, UnavailableJobRebuildsTheBackendAndTheNextJobSucceeds) {
  auto failures_left = std::make_shared<std::atomic<int>>(1);
  auto begun = std::make_shared<std::atomic<int>>(0);
  auto built = std::make_shared<std::atomic<int>>(0);
  ContextPoolOptions options;
  options.workers = 1;
  options.make_backend = [=]() -> StatusOr<std::unique_ptr<SliceBackend>> {
    built->fetch_add(1);
    return std::unique_ptr<SliceBackend>(
        std::make_unique<FlakyBackend>(std::make_unique<CpuSliceBackend>(1), failures_left, begun));
  };
  std::unique_ptr<ContextPool> pool = CreateOrDie(options);
  ASSERT_TRUE(pool);
  EXPECT_EQ(pool->Renderers(), (std::vector<std::string>{"flaky cpu"}));
  const PoolJob job = AnalyticPoolJobs()[0];

  auto failed = pool->Submit(job.mesh, job.grid, job.options);
  StatusOr<VoxelizeResult> first = GetOrDie(failed, "failing job");
  EXPECT_EQ(first.status().code(), StatusCode::kUnavailable) << first.status().ToString();

  auto next = pool->Submit(job.mesh, job.grid, job.options);
  StatusOr<VoxelizeResult> second = GetOrDie(next, "job after rebuild");
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  EXPECT_TRUE(second->volume == testing::RunCpu(*job.mesh, job.grid, job.options));
  EXPECT_EQ(pool->rebuilds(), 1u);
  EXPECT_EQ(built->load(), 2);
  EXPECT_EQ(begun->load(), 2);
}

TEST(ContextPoolTest, FailedRebuildsAreRetriedAndTheNextJobSucceeds) {
  // Build 1 works, its job fails; builds 2 and 3 fail; build 4 works.
  auto failures_left = std::make_shared<std::atomic<int>>(1);
  auto begun = std::make_shared<std::atomic<int>>(0);
  auto built = std::make_shared<std::atomic<int>>(0);
  ContextPoolOptions options;
  options.workers = 1;
  options.make_backend = [=]() -> StatusOr<std::unique_ptr<SliceBackend>> {
    const int n = built->fetch_add(1) + 1;
    if (n == 2 || n == 3) return Unavailable("injected: no device");
    return std::unique_ptr<SliceBackend>(
        std::make_unique<FlakyBackend>(std::make_unique<CpuSliceBackend>(1), failures_left, begun));
  };
  std::unique_ptr<ContextPool> pool = CreateOrDie(options);
  ASSERT_TRUE(pool);
  const PoolJob job = AnalyticPoolJobs()[1];
  auto failed = pool->Submit(job.mesh, job.grid, job.options);
  EXPECT_EQ(GetOrDie(failed, "failing job").status().code(), StatusCode::kUnavailable);

  // With its only worker broken the pool fails fast instead of queueing.
  const auto give_up = std::chrono::steady_clock::now() + testing::kJobTimeout;
  for (;;) {
    auto attempt = pool->Submit(job.mesh, job.grid, job.options);
    StatusOr<VoxelizeResult> r = GetOrDie(attempt, "job while rebuilding");
    if (r.ok()) {
      EXPECT_TRUE(r->volume == testing::RunCpu(*job.mesh, job.grid, job.options));
      break;
    }
    EXPECT_EQ(r.status().code(), StatusCode::kUnavailable) << r.status().ToString();
    ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "the worker never came back";
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(built->load(), 4);
  EXPECT_EQ(pool->rebuilds(), 1u);
  EXPECT_EQ(pool->Renderers(), (std::vector<std::string>{"flaky cpu"}));
}

TEST(ContextPoolTest, CreateFailsOnlyWhenNoWorkerGetsABackend) {
  ContextPoolOptions none;
  none.workers = 2;
  none.make_backend = []() -> StatusOr<std::unique_ptr<SliceBackend>> {
    return Unavailable("injected: EGL_BAD_ALLOC");
  };
  StatusOr<std::unique_ptr<ContextPool>> failed = ContextPool::Create(none);
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(failed.status().message().find("injected: EGL_BAD_ALLOC"), std::string::npos)
      << failed.status().message();

  ContextPoolOptions zero = CpuPool(0);
  EXPECT_EQ(ContextPool::Create(zero).status().code(), StatusCode::kInvalidArgument);

  // One of two first builds fails: the pool starts and that worker recovers on its own.
  auto built = std::make_shared<std::atomic<int>>(0);
  ContextPoolOptions one;
  one.workers = 2;
  one.make_backend = [built]() -> StatusOr<std::unique_ptr<SliceBackend>> {
    if (built->fetch_add(1) == 0) return Unavailable("injected: first build");
    return std::unique_ptr<SliceBackend>(std::make_unique<CpuSliceBackend>(1));
  };
  std::unique_ptr<ContextPool> pool = CreateOrDie(one);
  ASSERT_TRUE(pool);
  const auto give_up = std::chrono::steady_clock::now() + testing::kJobTimeout;
  while (pool->rebuilds() < 1) {
    ASSERT_LT(std::chrono::steady_clock::now(), give_up);
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(pool->Renderers(), (std::vector<std::string>{"cpu", "cpu"}));
}

TEST(ContextPoolTest, CancelledTokenAtPickupAnswersCancelledWithoutRunning) {
  std::unique_ptr<ContextPool> pool = CreateOrDie(CpuPool(1));
  ASSERT_TRUE(pool);
  auto ran = std::make_shared<std::atomic<bool>>(false);
  auto lease = [ran](Voxelizer&) {
    ran->store(true);
    return Status::Ok();
  };

  auto early = std::make_shared<CancelToken>();
  early->Cancel();
  auto cancelled_before_submit = pool->Lease(lease, early);
  EXPECT_EQ(GetOrDie(cancelled_before_submit, "cancelled lease").code(), StatusCode::kCancelled);

  // Cancelled while queued behind a running job.
  Blocker blocker(*pool);
  auto late = std::make_shared<CancelToken>();
  const PoolJob job = AnalyticPoolJobs()[0];
  auto queued_job = pool->Submit(job.mesh, job.grid, job.options, late);
  auto queued_lease = pool->Lease(lease, late);
  late->Cancel();
  EXPECT_TRUE(blocker.Release().ok());
  EXPECT_EQ(GetOrDie(queued_job, "cancelled job").status().code(), StatusCode::kCancelled);
  EXPECT_EQ(GetOrDie(queued_lease, "cancelled lease").code(), StatusCode::kCancelled);
  EXPECT_FALSE(ran->load());
  EXPECT_EQ(pool->rebuilds(), 0u);
}

TEST(ContextPoolTest, ExpiredDeadlineAnswersDeadlineExceeded) {
  std::unique_ptr<ContextPool> pool = CreateOrDie(CpuPool(1));
  ASSERT_TRUE(pool);
  const PoolJob job = AnalyticPoolJobs()[0];
  auto past = std::make_shared<CancelToken>(std::chrono::steady_clock::now() - 1s);
  auto expired = pool->Submit(job.mesh, job.grid, job.options, past);
  EXPECT_EQ(GetOrDie(expired, "expired job").status().code(), StatusCode::kDeadlineExceeded);

  // Expires while queued.
  Blocker blocker(*pool);
  auto soon = std::make_shared<CancelToken>(std::chrono::steady_clock::now() + 20ms);
  auto queued = pool->Submit(job.mesh, job.grid, job.options, soon);
  std::this_thread::sleep_for(50ms);
  EXPECT_TRUE(blocker.Release().ok());
  EXPECT_EQ(GetOrDie(queued, "queued job").status().code(), StatusCode::kDeadlineExceeded);

  // A live token runs.
  auto later = std::make_shared<CancelToken>(std::chrono::steady_clock::now() + testing::kJobTimeout);
  auto fine = pool->Submit(job.mesh, job.grid, job.options, later);
  EXPECT_TRUE(GetOrDie(fine, "live job").ok());
}

TEST(ContextPoolTest, DestroyingThePoolCancelsQueuedJobsAndEndsEveryFuture) {
  std::unique_ptr<ContextPool> pool = CreateOrDie(CpuPool(1));
  ASSERT_TRUE(pool);
  auto blocker = std::make_unique<Blocker>(*pool);
  const PoolJob job = AnalyticPoolJobs()[1];
  std::vector<std::future<StatusOr<VoxelizeResult>>> queued;
  for (int i = 0; i < 16; ++i) queued.push_back(pool->Submit(job.mesh, job.grid, job.options));
  auto ran = std::make_shared<std::atomic<bool>>(false);
  auto queued_lease = pool->Lease([ran](Voxelizer&) {
    ran->store(true);
    return Status::Ok();
  });

  // The destructor answers the queue before it waits for the running blocker.
  std::promise<void> destroyed;
  std::future<void> destroyed_future = destroyed.get_future();
  std::thread destroyer([&pool, &destroyed] {
    pool.reset();
    destroyed.set_value();
  });
  for (size_t i = 0; i < queued.size(); ++i) {
    StatusOr<VoxelizeResult> r = GetOrDie(queued[i], "queued job " + std::to_string(i), 30s);
    EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
    EXPECT_NE(r.status().message().find("shutting down"), std::string::npos);
  }
  EXPECT_EQ(GetOrDie(queued_lease, "queued lease", 30s).code(), StatusCode::kCancelled);
  EXPECT_EQ(destroyed_future.wait_for(10ms), std::future_status::timeout)
      << "the destructor must wait for the running job";
  EXPECT_TRUE(blocker->Release().ok());
  GetOrDie(destroyed_future, "pool destructor", 30s);
  destroyer.join();
  EXPECT_FALSE(ran->load());
}

TEST(ContextPoolTest, LeaseRunsOnAWorkerThreadAndExceptionsBecomeInternal) {
  std::unique_ptr<ContextPool> pool = CreateOrDie(CpuPool(1));
  ASSERT_TRUE(pool);
  auto seen = std::make_shared<std::thread::id>();
  auto name = std::make_shared<std::string>();
  auto lease = pool->Lease([seen, name](Voxelizer& voxelizer) {
    *seen = std::this_thread::get_id();
    *name = voxelizer.backend().Name();
    return Status::Ok();
  });
  ASSERT_TRUE(GetOrDie(lease, "lease").ok());
  EXPECT_NE(*seen, std::this_thread::get_id());
  EXPECT_EQ(*name, "cpu");

  auto throws = pool->Lease([](Voxelizer&) -> Status { throw std::runtime_error("boom"); });
  const Status thrown = GetOrDie(throws, "throwing lease");
  EXPECT_EQ(thrown.code(), StatusCode::kInternal);
  EXPECT_NE(thrown.message().find("boom"), std::string::npos);

  auto null_mesh = pool->Submit(nullptr, testing::UnitGrid({4, 4, 4}), VoxelizeOptions{});
  EXPECT_EQ(GetOrDie(null_mesh, "null mesh").status().code(), StatusCode::kInvalidArgument);
  auto empty = pool->Lease(nullptr);
  EXPECT_EQ(GetOrDie(empty, "empty lease").code(), StatusCode::kInvalidArgument);

  // The pool still serves after all that.
  const PoolJob job = AnalyticPoolJobs()[0];
  auto after = pool->Submit(job.mesh, job.grid, job.options);
  EXPECT_TRUE(GetOrDie(after, "job after errors").ok());
  EXPECT_EQ(pool->rebuilds(), 0u);
}

TEST(EglDeviceChoiceTest, SingleChoicesAllAndListsOfDistinctIndices) {
  for (const char* one : {"auto", "hardware", "software", "0", "12"}) {
    StatusOr<EglDeviceChoice> c = ParseEglDeviceChoice(one);
    ASSERT_TRUE(c.ok()) << one << ": " << c.status().ToString();
    EXPECT_EQ(c->kind, EglDeviceChoice::Kind::kOne) << one;
  }
  StatusOr<EglDeviceChoice> all = ParseEglDeviceChoice("all");
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->kind, EglDeviceChoice::Kind::kAll);
  StatusOr<EglDeviceChoice> list = ParseEglDeviceChoice("2,0,1");
  ASSERT_TRUE(list.ok()) << list.status().ToString();
  EXPECT_EQ(list->kind, EglDeviceChoice::Kind::kList);
  EXPECT_EQ(list->indices, (std::vector<int>{2, 0, 1}));
}

TEST(EglDeviceChoiceTest, BadListsAreInvalidArgumentSayingWhatIsWrong) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "egl_device: empty"},
      {"0,x", "egl_device: 'x' is not a device index"},
      {"0,,1", "egl_device: '' is not a device index"},
      {"0,", "egl_device: '' is not a device index"},
      {"-1", "egl_device: '-1' is not a device index"},
      {"gpu0", "egl_device: 'gpu0' is not a device index"},
      {"1,0,1", "egl_device: device 1 is listed twice in '1,0,1'"},
      {"ALL", "egl_device: 'ALL' is not a device index"},
  };
  for (const auto& [text, message] : cases) {
    StatusOr<EglDeviceChoice> c = ParseEglDeviceChoice(text);
    ASSERT_FALSE(c.ok()) << "'" << text << "'";
    EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(c.status().message().rfind(message, 0), 0u) << "'" << text << "' -> " << c.status().message();
  }
}

// Neither the CPU backend nor a single choice asks EGL anything: every worker as configured.
TEST(WorkerBackendOptionsTest, CpuBackendAndSingleChoicesGiveEveryWorkerTheSameOptions) {
  for (const auto& [kind, device] : std::vector<std::pair<BackendKind, std::string>>{
           {BackendKind::kCpu, "all"}, {BackendKind::kCpu, "0,5"}, {BackendKind::kGl, "software"},
           {BackendKind::kAuto, "auto"}, {BackendKind::kGl, "3"}}) {
    BackendOptions options;
    options.kind = kind;
    options.egl_device = device;
    StatusOr<std::vector<BackendOptions>> spread = WorkerBackendOptions(options, 3);
    ASSERT_TRUE(spread.ok()) << device << ": " << spread.status().ToString();
    ASSERT_EQ(spread->size(), 3u);
    for (const BackendOptions& worker : *spread) {
      EXPECT_EQ(worker.kind, kind);
      EXPECT_EQ(worker.egl_device, device);
    }
  }
  BackendOptions bad;
  bad.kind = BackendKind::kCpu;
  bad.egl_device = "0,0";
  EXPECT_EQ(WorkerBackendOptions(bad, 2).status().code(), StatusCode::kInvalidArgument);
  ContextPoolOptions pool = CpuPool(2);
  pool.backend.egl_device = "0,x";
  EXPECT_EQ(ContextPool::Create(pool).status().code(), StatusCode::kInvalidArgument);
}

TEST(ContextPoolTest, WorkerInfosCountTheJobsEachWorkerTook) {
  std::unique_ptr<ContextPool> pool = CreateOrDie(CpuPool(1));
  ASSERT_TRUE(pool);
  const PoolJob job = AnalyticPoolJobs()[0];
  for (int i = 0; i < 3; ++i) {
    auto f = pool->Submit(job.mesh, job.grid, job.options);
    ASSERT_TRUE(GetOrDie(f, "job").ok());
  }
  const std::vector<ContextPool::WorkerInfo> workers = pool->WorkerInfos();
  ASSERT_EQ(workers.size(), 1u);
  EXPECT_EQ(workers[0].renderer, "cpu");
  EXPECT_EQ(workers[0].jobs, 3u);
}

// The warm-up runs on each worker's own thread after its build, before Create returns and
// before the worker takes a job, and again after a rebuild; it is not counted as a job.
TEST(ContextPoolTest, WarmUpRunsOnEveryWorkerBeforeCreateReturnsAndAfterEachRebuild) {
  auto warmed = std::make_shared<std::atomic<int>>(0);
  ContextPoolOptions options = CpuPool(2);
  options.warm_up = [warmed](Voxelizer&) {
    std::this_thread::sleep_for(20ms);  // a slow warm-up must still finish before Create returns
    warmed->fetch_add(1);
    return Status::Ok();
  };
  std::unique_ptr<ContextPool> pool = CreateOrDie(options);
  ASSERT_TRUE(pool);
  EXPECT_EQ(warmed->load(), 2) << "one warm-up per worker, all done when Create returns";
  for (const ContextPool::WorkerInfo& worker : pool->WorkerInfos()) EXPECT_EQ(worker.jobs, 0u);

  // One worker, so that the next job waits for the rebuild.
  warmed->store(0);
  options.workers = 1;
  pool = CreateOrDie(options);
  ASSERT_TRUE(pool);
  ASSERT_EQ(warmed->load(), 1);
  auto lost = pool->Lease([](Voxelizer&) { return Unavailable("injected lost context"); });
  EXPECT_EQ(GetOrDie(lost, "lost context").code(), StatusCode::kUnavailable);
  const PoolJob job = AnalyticPoolJobs()[0];
  auto next = pool->Submit(job.mesh, job.grid, job.options);
  ASSERT_TRUE(GetOrDie(next, "job after rebuild").ok());
  EXPECT_EQ(pool->rebuilds(), 1u);
  EXPECT_EQ(warmed->load(), 2) << "the rebuilt backend is warmed up too";
}

TEST(ContextPoolTest, WarmUpUnavailableFailsTheBuildAndOtherErrorsLetTheWorkerServe) {
  ContextPoolOptions options = CpuPool(1);
  options.warm_up = [](Voxelizer&) { return Unavailable("injected: context lost in warm-up"); };
  StatusOr<std::unique_ptr<ContextPool>> failed = ContextPool::Create(options);
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(failed.status().message().find("context lost in warm-up"), std::string::npos)
      << failed.status().ToString();

  options.warm_up = [](Voxelizer&) -> Status { throw std::runtime_error("warm-up threw"); };
  std::unique_ptr<ContextPool> pool = CreateOrDie(options);
  ASSERT_TRUE(pool);
  const PoolJob job = AnalyticPoolJobs()[0];
  auto served = pool->Submit(job.mesh, job.grid, job.options);
  StatusOr<VoxelizeResult> result = GetOrDie(served, "job after a failed warm-up");
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_TRUE(result->volume == testing::RunCpu(*job.mesh, job.grid, job.options));
}

}  // namespace
}  // namespace voxel::gpu
