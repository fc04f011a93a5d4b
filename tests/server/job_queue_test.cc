#include "server/job_queue.h"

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

TEST(JobQueueTest, AJobOverTheWholeBudgetSaysSo) {
  JobQueue queue(AdmissionLimits{10, 1, uint64_t(1) << 20});
  auto t = queue.Admit(uint64_t(5) << 20);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("coarser grid"), std::string::npos);
}

TEST(JobQueueTest, EstimateGrowsWithTheGridAndTheMesh) {
  Grid grid;
  grid.dims = {100, 100, 100};
  EXPECT_EQ(EstimateJobBytes(grid, 0, 0), 125000u * 12);
  EXPECT_EQ(EstimateJobBytes(grid, 10, 20), 125000u * 12 + 30);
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
