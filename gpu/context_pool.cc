#include "gpu/context_pool.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <system_error>
#include <utility>

namespace voxel::gpu {
namespace {

// A lost context usually comes back at once; a missing device does not, and hammering the
// driver every few milliseconds would only fill the log.
constexpr std::chrono::milliseconds kFirstBackoff{10};
constexpr std::chrono::milliseconds kMaxBackoff{2000};

template <typename T>
std::future<T> Ready(T value) {
  std::promise<T> promise;
  promise.set_value(std::move(value));
  return promise.get_future();
}

}  // namespace

StatusOr<std::unique_ptr<ContextPool>> ContextPool::Create(const ContextPoolOptions& options) {
  if (options.workers == 0) return InvalidArgument("context pool: workers must be at least 1");
  std::vector<BackendOptions> backends(options.workers, options.backend);
  if (!options.make_backend) {
    ASSIGN_OR_RETURN(backends, WorkerBackendOptions(options.backend, options.workers));
  }
  std::unique_ptr<ContextPool> pool(new ContextPool(options));
  for (size_t i = 0; i < backends.size(); ++i) pool->workers_[i].backend = backends[i];
  for (size_t i = 0; i < pool->workers_.size(); ++i) {
    try {
      pool->workers_[i].thread = std::thread(&ContextPool::WorkerMain, pool.get(), i);
    } catch (const std::system_error& e) {
      // The pool's destructor stops and joins the workers already running.
      return Unavailable(std::string("context pool: cannot start worker thread: ") + e.what());
    }
  }
  std::unique_lock<std::mutex> lock(pool->mutex_);
  pool->started_.wait(lock, [&] {
    return std::all_of(pool->workers_.begin(), pool->workers_.end(),
                       [](const Worker& w) { return w.started; });
  });
  if (pool->healthy_ > 0) return pool;
  std::string errors;
  for (const Worker& worker : pool->workers_) {
    const std::string& error = worker.error;
    if (errors.find(error) == std::string::npos)  // every worker usually fails the same way
      errors += (errors.empty() ? "" : "; ") + error;
  }
  lock.unlock();
  return Unavailable("context pool: no worker could create a backend: " + errors);
}

ContextPool::ContextPool(const ContextPoolOptions& options)
    : options_(options), workers_(options.workers) {}

ContextPool::~ContextPool() {
  std::deque<Job> orphans;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    orphans.swap(queue_);
  }
  wake_.notify_all();
  stop_.notify_all();
  for (Job& job : orphans) job.reject(Cancelled("pool shutting down"));
  for (Worker& worker : workers_)
    if (worker.thread.joinable()) worker.thread.join();
}

std::future<StatusOr<VoxelizeResult>> ContextPool::Submit(std::shared_ptr<const Mesh> mesh,
                                                          Grid grid, VoxelizeOptions options,
                                                          std::shared_ptr<const CancelToken> token) {
  if (!mesh) return Ready(StatusOr<VoxelizeResult>(InvalidArgument("context pool: null mesh")));
  auto promise = std::make_shared<std::promise<StatusOr<VoxelizeResult>>>();
  std::future<StatusOr<VoxelizeResult>> future = promise->get_future();
  Job job;
  job.token = std::move(token);
  job.run = [promise, mesh = std::move(mesh), grid, options,
             token = job.token](Voxelizer& voxelizer) {
    static const CancelToken kNever;
    StatusOr<VoxelizeResult> result =
        voxelizer.Voxelize(*mesh, grid, options, token ? *token : kNever);
    Status status = result.status();
    promise->set_value(std::move(result));
    return status;
  };
  job.reject = [promise](Status status) {
    promise->set_value(StatusOr<VoxelizeResult>(std::move(status)));
  };
  Enqueue(std::move(job));
  return future;
}

std::future<Status> ContextPool::Lease(std::function<Status(Voxelizer&)> fn,
                                       std::shared_ptr<const CancelToken> token) {
  if (!fn) return Ready(InvalidArgument("context pool: empty lease function"));
  auto promise = std::make_shared<std::promise<Status>>();
  std::future<Status> future = promise->get_future();
  Job job;
  job.token = std::move(token);
  job.run = [promise, fn = std::move(fn)](Voxelizer& voxelizer) {
    Status status = fn(voxelizer);
    promise->set_value(status);
    return status;
  };
  job.reject = [promise](Status status) { promise->set_value(std::move(status)); };
  Enqueue(std::move(job));
  return future;
}

std::vector<std::string> ContextPool::Renderers() const {
  std::vector<std::string> names;
  for (const WorkerInfo& worker : WorkerInfos()) names.push_back(worker.renderer);
  return names;
}

std::vector<ContextPool::WorkerInfo> ContextPool::WorkerInfos() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<WorkerInfo> infos;
  for (const Worker& worker : workers_) infos.push_back({worker.renderer, worker.jobs});
  return infos;
}

size_t ContextPool::queued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return queue_.size();
}

void ContextPool::Enqueue(Job job) {
  Status refusal;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) {
      refusal = Cancelled("pool shutting down");
    } else if (healthy_ == 0) {
      refusal = Unavailable("context pool: no worker has a backend: " + last_error_);
    } else {
      queue_.push_back(std::move(job));
    }
  }
  // Answered outside the lock: a continuation on the future must not run under our mutex.
  if (!refusal.ok()) {
    job.reject(std::move(refusal));
    return;
  }
  wake_.notify_one();
}

void ContextPool::WorkerMain(size_t index) {
  std::unique_ptr<Voxelizer> voxelizer;  // lives and dies on this thread, with its context
  (void)Build(index, &voxelizer, /*first=*/true);
  std::chrono::milliseconds backoff = kFirstBackoff;
  for (;;) {
    if (!voxelizer) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        if (stop_.wait_for(lock, backoff, [this] { return stopping_; })) break;
      }
      backoff = std::min(backoff * 2, kMaxBackoff);
      (void)Build(index, &voxelizer, /*first=*/false);
      continue;
    }
    backoff = kFirstBackoff;
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) break;  // the destructor has answered whatever was queued
      job = std::move(queue_.front());
      queue_.pop_front();
      ++workers_[index].jobs;
    }
    if (RunJob(job, *voxelizer).code() == StatusCode::kUnavailable) {
      voxelizer.reset();  // before building anew: the driver may need the memory back
      (void)Build(index, &voxelizer, /*first=*/false);
    }
  }
}

Status ContextPool::Build(size_t index, std::unique_ptr<Voxelizer>* voxelizer, bool first) {
  StatusOr<std::unique_ptr<SliceBackend>> backend =
      options_.make_backend ? options_.make_backend() : CreateBackend(workers_[index].backend);
  Status status;
  std::unique_ptr<Voxelizer> built;
  if (!backend.ok()) {
    status = backend.status();
  } else if (!backend.value()) {
    status = Internal("context pool: make_backend returned no backend");
  } else {
    built = std::make_unique<Voxelizer>(std::move(backend).value());
    if (options_.warm_up) {
      Status warmed;
      try {
        warmed = options_.warm_up(*built);
      } catch (const std::exception& e) {
        warmed = Internal(std::string("context pool: warm-up threw: ") + e.what());
      }
      if (warmed.code() == StatusCode::kUnavailable) {
        status = warmed;
        built.reset();
      }
    }
  }
  const std::string renderer =
      built ? built->backend().Name() : "unavailable: " + status.ToString();

  std::deque<Job> orphans;
  std::string error;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    Worker& worker = workers_[index];
    worker.renderer = renderer;
    worker.error = built ? std::string() : status.ToString();
    worker.started = true;
    if (built && !worker.healthy) ++healthy_;
    if (!built && worker.healthy) --healthy_;
    worker.healthy = bool(built);
    if (!built) {
      last_error_ = status.ToString();
      // Nobody left to serve the queue: answer it now rather than let callers wait out a
      // device that may never come back.
      if (healthy_ == 0) orphans.swap(queue_);
      error = last_error_;
    }
  }
  if (first) started_.notify_all();
  if (built && !first) rebuilds_.fetch_add(1, std::memory_order_relaxed);
  for (Job& job : orphans) job.reject(Unavailable("context pool: no worker has a backend: " + error));
  *voxelizer = std::move(built);
  return status;
}

Status ContextPool::RunJob(Job& job, Voxelizer& voxelizer) {
  if (job.token) {
    Status check = job.token->Check();
    if (!check.ok()) {
      job.reject(check);
      return check;
    }
  }
  // run answers the caller only as its last step, so if it throws nobody has been answered.
  try {
    return job.run(voxelizer);
  } catch (const std::exception& e) {
    Status status = Internal(std::string("context pool: job threw: ") + e.what());
    job.reject(status);
    return status;
  } catch (...) {
    Status status = Internal("context pool: job threw a non-standard exception");
    job.reject(status);
    return status;
  }
}

}  // namespace voxel::gpu
