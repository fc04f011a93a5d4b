#include "server/job_queue.h"
#include "server/mesh_decoding.h"

#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace voxel::server {
namespace {

TEST(JobQueueTest, CapacityCountsQueuedAndRunningJobs) {
  JobQueue queue(AdmissionLimits{1, 2, 1000});
  std::vector<std::shared_ptr<JobQueue::Ticket>> tickets;
  for (int i = 0; i < 3; ++i) {
    StatusOr<std::shared_ptr<JobQueue::Ticket>> t = queue.Admit(10);
    ASSERT_TRUE(t.ok()) << i;
    tickets.push_back(t.value());
  }
  StatusOr<std::shared_ptr<JobQueue::Ticket>> full = queue.Admit(10);
  ASSERT_FALSE(full.ok());
  EXPECT_EQ(full.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(full.status().message().find("queue full"), std::string::npos);

  tickets[0]->MarkRunning();
  EXPECT_EQ(queue.queued(), 2u);
  EXPECT_EQ(queue.running(), 1u);
  EXPECT_FALSE(queue.Admit(10).ok());  // running still counts
  tickets[0]->MarkDone();
  EXPECT_EQ(queue.running(), 0u);
  EXPECT_TRUE(queue.Admit(10).ok());  // the slot is free although the ticket lives
}

TEST(JobQueueTest, MemoryStaysReservedUntilTheTicketDies) {
  JobQueue queue(AdmissionLimits{10, 1, 100});
  auto a = queue.Admit(60);
  ASSERT_TRUE(a.ok());
  a.value()->MarkDone();
  EXPECT_EQ(queue.reserved_bytes(), 60u);
  auto b = queue.Admit(50);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(b.status().message().find("memory budget"), std::string::npos);
  a = Status(StatusCode::kCancelled, "dropped");  // releases the only reference
  EXPECT_EQ(queue.reserved_bytes(), 0u);
  EXPECT_TRUE(queue.Admit(50).ok());
}

// What the workers keep between jobs is set aside: jobs and uploads share what is left, and a
// job that would fit the whole budget but not the rest is refused for good (not "retry later").
TEST(JobQueueTest, WorkersKeptMemoryIsSetAsideFromTheBudget) {
  constexpr uint64_t M = uint64_t(1) << 20;
  JobQueue queue(AdmissionLimits{10, 2, 100 * M, 30 * M});
  bool retry_later = true;
  auto too_big = queue.Admit(71 * M, &retry_later);
  ASSERT_FALSE(too_big.ok());
  EXPECT_FALSE(retry_later);
  EXPECT_NE(too_big.status().message().find("30 MiB of it kept by the workers"), std::string::npos)
      << too_big.status().message();
  auto a = queue.Admit(50 * M);
  ASSERT_TRUE(a.ok());
  EXPECT_FALSE(queue.Admit(21 * M).ok()) << "50 MiB reserved of the 70 jobs may use";
  JobQueue::UploadHold upload = queue.HoldForUpload();
  EXPECT_FALSE(upload.GrowTo(21 * M));
  EXPECT_TRUE(upload.GrowTo(20 * M));
  EXPECT_EQ(queue.reserved_bytes(), 70 * M) << "kept memory is not a reservation";
  JobQueue clamped(AdmissionLimits{10, 2, 100 * M, 500 * M});  // more kept than budget: nothing left
  EXPECT_FALSE(clamped.Admit(1).ok());
}

TEST(JobQueueTest, UploadHoldsShareTheBudgetWithJobs) {
  JobQueue queue(AdmissionLimits{10, 1, 100});
  JobQueue::UploadHold first = queue.HoldForUpload();
  EXPECT_TRUE(first.GrowTo(30));
  EXPECT_TRUE(first.GrowTo(60));
  EXPECT_TRUE(first.GrowTo(10)) << "shrinking changes nothing";
  EXPECT_EQ(first.bytes(), 60u);
  EXPECT_EQ(queue.reserved_bytes(), 60u);
  JobQueue::UploadHold second = queue.HoldForUpload();
  EXPECT_FALSE(second.GrowTo(41)) << "over the 40 bytes left";
  EXPECT_EQ(second.bytes(), 0u);
  EXPECT_TRUE(second.GrowTo(40));
  bool retry_later = false;
  EXPECT_EQ(queue.Admit(1, &retry_later).status().code(), StatusCode::kResourceExhausted);
  EXPECT_TRUE(retry_later);
  {
    JobQueue::UploadHold moved = std::move(second);
    EXPECT_EQ(second.bytes(), 0u);
    EXPECT_EQ(queue.reserved_bytes(), 100u);
  }  // the moved-to hold gives its 40 back
  EXPECT_EQ(queue.reserved_bytes(), 60u);
  first.Release();
  EXPECT_EQ(queue.reserved_bytes(), 0u);
  EXPECT_TRUE(queue.Admit(100).ok());
}

TEST(JobQueueTest, AJobOverTheWholeBudgetSaysSo) {
  JobQueue queue(AdmissionLimits{10, 1, uint64_t(1) << 20});
  auto t = queue.Admit(uint64_t(5) << 20);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("coarser grid"), std::string::npos);
}

TEST(JobQueueTest, EstimateAddsTheUploadTheMeshAndTheReplyToTheEngine) {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.triangles = {{0, 1, 2}};
  Grid grid;
  grid.dims = {100, 100, 100};
  grid.voxel_size = 0.01;
  const gpu::VoxelizeOptions options;
  const gpu::EngineMemory volumes;  // the volume model
  const uint64_t engine = gpu::EstimateEngineBytes(mesh, grid, options, volumes);
  EXPECT_GE(engine, 125000u * 12);
  EXPECT_EQ(EstimateJobBytes(mesh, grid, options, volumes, 0, 0), engine + MeshBytes(mesh));
  EXPECT_EQ(EstimateJobBytes(mesh, grid, options, volumes, 10, 1000),
            engine + MeshBytes(mesh) + 10 + 1000);
  // The reply buffer counts at most 4 bytes a voxel (and a little).
  grid.dims = {2, 2, 2};
  EXPECT_EQ(EstimateJobBytes(mesh, grid, options, volumes, 0, uint64_t(1) << 30) -
                EstimateJobBytes(mesh, grid, options, volumes, 0, 0),
            8u * 4 + 64);
}

TEST(JobQueueTest, ConcurrentAdmissionNeverExceedsCapacity) {
  JobQueue queue(AdmissionLimits{3, 2, 1 << 30});
  std::atomic<int> live{0}, peak{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t)
    threads.emplace_back([&] {
      for (int i = 0; i < 2000; ++i) {
        auto ticket = queue.Admit(1);
        if (!ticket.ok()) continue;
        const int now = ++live;
        int p = peak.load();
        while (now > p && !peak.compare_exchange_weak(p, now)) {
        }
        ticket.value()->MarkRunning();
        --live;
        ticket.value()->MarkDone();
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_LE(peak.load(), 5);
  EXPECT_EQ(queue.queued() + queue.running(), 0u);
  EXPECT_EQ(queue.reserved_bytes(), 0u);
}

}  // namespace
}  // namespace voxel::server
