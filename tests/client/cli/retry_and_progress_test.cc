#include <random>
#include <string>

#include <gtest/gtest.h>

#include "client/cli/progress_display.h"
#include "client/cli/retry_policy.h"

namespace voxel::client {
namespace {

TEST(RetryPolicyTest, BackoffGrowsWithJitterWithinBoundsAndIsCapped) {
  RetryPolicy policy;
  policy.initial_backoff = std::chrono::milliseconds(100);
  policy.max_backoff = std::chrono::milliseconds(1000);
  policy.multiplier = 2.0;
  policy.jitter = 0.25;
  std::mt19937_64 rng(7);
  bool varied = false;
  for (int trial = 0; trial < 50; ++trial) {
    const int64_t first = BackoffDelay(policy, 1, rng).count();
    const int64_t third = BackoffDelay(policy, 3, rng).count();
    const int64_t tenth = BackoffDelay(policy, 10, rng).count();
    EXPECT_GE(first, 75);
    EXPECT_LE(first, 125);
    EXPECT_GE(third, 300);
    EXPECT_LE(third, 500);
    EXPECT_GE(tenth, 750);
    EXPECT_LE(tenth, 1250);
    varied |= first != 100;
  }
  EXPECT_TRUE(varied) << "no jitter";
}

TEST(RetryPolicyTest, OnlyOverloadAndUnavailabilityAreRetryable) {
  EXPECT_TRUE(IsRetryable(Unavailable("connection refused")));
  EXPECT_TRUE(IsRetryable(ResourceExhausted("queue full")));
  EXPECT_FALSE(IsRetryable(InvalidArgument("resolution")));
  EXPECT_FALSE(IsRetryable(DeadlineExceeded("late")));
  EXPECT_FALSE(IsRetryable(Internal("checksum mismatch")));
}

// Everything written to `sink`; closes it.
std::string ReadBackAndClose(std::FILE* sink) {
  std::rewind(sink);
  char text[256] = {};
  const size_t n = std::fread(text, 1, sizeof text - 1, sink);
  std::fclose(sink);
  return std::string(text, n);
}

TEST(ProgressDisplayTest, RendersOverallAndFilesInFlightWithinTheWidth) {
  std::FILE* sink = std::tmpfile();
  ASSERT_NE(sink, nullptr);
  {
    ProgressDisplay display(sink, /*draw=*/false, /*summaries=*/true, 4);
    display.Finished(0, true);
    display.Finished(1, false);
    display.Update(2, "bunny.obj", "upload", 0.5);
    display.Update(3, "teapot.drc", "queue+voxelize", -1.0);
    const std::string line = display.Render(200);
    // (2 done + 0.5 of one) of 4 = 62.5% of 20 cells = 13 (rounded) filled.
    EXPECT_EQ(line.substr(0, 22), "[#############.......]") << line;
    EXPECT_NE(line.find("2/4 (1 failed)"), std::string::npos) << line;
    EXPECT_NE(line.find("bunny.obj upload 50%"), std::string::npos) << line;
    EXPECT_NE(line.find("teapot.drc queue+voxelize"), std::string::npos) << line;
    EXPECT_EQ(line.find("teapot.drc queue+voxelize "), std::string::npos) << "unknown fraction shown";
    EXPECT_LE(display.Render(30).size(), 30u);
    display.PrintSummary("a summary");
    display.PrintError("an error");
  }
  EXPECT_EQ(ReadBackAndClose(sink), "a summary\nan error\n") << "not drawing: no status line";
}

TEST(ProgressDisplayTest, QuietPrintsErrorsButNotSummaries) {
  std::FILE* sink = std::tmpfile();
  ASSERT_NE(sink, nullptr);
  {
    ProgressDisplay display(sink, false, /*summaries=*/false, 1);
    display.PrintSummary("a summary");
    display.PrintError("an error");
  }
  EXPECT_EQ(ReadBackAndClose(sink), "an error\n");
}

}  // namespace
}  // namespace voxel::client
