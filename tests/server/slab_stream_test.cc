#include "server/slab_stream.h"

#include <atomic>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/common/random_volume.h"

#include "common/rle.h"

namespace voxel::server {
namespace {

namespace v1 = ::voxelizer::v1;

BitVolume SlabOf(const BitVolume& v, uint32_t x) {
  BitVolume slab({1, v.dims().y, v.dims().z});
  std::copy(v.Row(x, 0), v.Row(x, 0) + size_t(v.dims().z) * v.row_words(), slab.data());
  return slab;
}

// A writer whose writes complete at once: on each resume it takes everything the stream has.
struct EagerWriter {
  SlabStream* stream = nullptr;
  std::vector<v1::VoxelizeResponse> written;
  std::optional<Status> outcome;
  int resumes = 0;

  void Drain() {
    for (;;) {
      v1::VoxelizeResponse message;
      Status status;
      switch (stream->Next(&message, &status)) {
        case SlabStream::Step::kWrite: written.push_back(std::move(message)); continue;
        case SlabStream::Step::kFinish: outcome = status; return;
        case SlabStream::Step::kWait: return;
      }
    }
  }
};

// The resume of a writer that takes one message and whose write then never completes.
std::function<void()> TakeOneAndHang(SlabStream** stream, int* resumes) {
  return [stream, resumes] {
    ++*resumes;
    v1::VoxelizeResponse message;
    Status status;
    EXPECT_EQ((*stream)->Next(&message, &status), SlabStream::Step::kWrite);
  };
}

TEST(SlabStreamTest, SlabsArriveAsHeaderRunsAndSummaryThatDecodeToTheVolume) {
  for (size_t chunk_bytes : {size_t(1), size_t(300), size_t(1) << 20}) {
    for (glm::uvec3 dims : {glm::uvec3(17, 70, 9), glm::uvec3(5, 64, 3), glm::uvec3(9, 1, 1)}) {
      const BitVolume volume = testing::RandomVolume(dims, 7, 0.3);
      EagerWriter writer;
      SlabStreamLimits limits;
      limits.chunk_bytes = chunk_bytes;
      SlabStream stream(limits, [&] {
        ++writer.resumes;
        writer.Drain();
      });
      writer.stream = &stream;
      v1::VolumeHeader header;
      header.set_nx(dims.x);
      ASSERT_TRUE(stream.Start(header).ok());
      for (uint32_t x = 0; x < dims.x; ++x) ASSERT_TRUE(stream.AddSlab(x, SlabOf(volume, x)).ok());
      stream.End(Status::Ok(), {{"draw", 1.5}}, SummaryCounts{7, 5, 9});
      ASSERT_TRUE(writer.outcome.has_value());
      EXPECT_TRUE(writer.outcome->ok()) << writer.outcome->ToString();

      ASSERT_GE(writer.written.size(), 3u);
      EXPECT_TRUE(writer.written.front().has_header());
      EXPECT_EQ(writer.written.front().header().nx(), dims.x);
      const v1::VolumeSummary& summary = writer.written.back().summary();
      ASSERT_TRUE(writer.written.back().has_summary());
      EXPECT_EQ(summary.crc32(), VolumeCrc32(volume));
      EXPECT_EQ(summary.solid_voxels(), volume.Count());
      EXPECT_EQ(summary.stage_ms().at("draw"), 1.5);
      EXPECT_TRUE(summary.stage_ms().count("encode"));
      EXPECT_EQ(summary.winding_evaluations(), 7u);
      EXPECT_EQ(summary.winding_voxels(), 5u);
      EXPECT_EQ(summary.readback_bytes(), 9u);
      BitVolume decoded(dims);
      uint32_t next = 0;
      for (size_t i = 1; i + 1 < writer.written.size(); ++i) {
        const v1::VoxelRuns& runs = writer.written[i].runs();
        ASSERT_EQ(runs.x_begin(), next);
        ASSERT_TRUE(DecodeRuns(runs.runs().data(), runs.runs_size(), runs.x_begin(),
                               runs.x_end(), &decoded).ok());
        next = runs.x_end();
      }
      EXPECT_EQ(next, dims.x);
      EXPECT_TRUE(decoded == volume) << chunk_bytes;
      if (chunk_bytes == 1) EXPECT_EQ(writer.written.size(), dims.x + 2u);  // one slab each
    }
  }
}

TEST(SlabStreamTest, AFailedJobEndsWithItsStatusAfterWhatWasQueued) {
  const BitVolume volume = testing::RandomVolume({4, 10, 10}, 3, 0.5);
  EagerWriter writer;
  SlabStreamLimits limits;
  limits.chunk_bytes = 1;
  SlabStream stream(limits, [&] { writer.Drain(); });
  writer.stream = &stream;
  ASSERT_TRUE(stream.Start(v1::VolumeHeader()).ok());
  ASSERT_TRUE(stream.AddSlab(0, SlabOf(volume, 0)).ok());
  ASSERT_TRUE(stream.AddSlab(1, SlabOf(volume, 1)).ok());
  stream.End(DeadlineExceeded("too slow"), {});
  ASSERT_TRUE(writer.outcome.has_value());
  EXPECT_EQ(writer.outcome->code(), StatusCode::kDeadlineExceeded);
  for (const auto& m : writer.written) EXPECT_FALSE(m.has_summary());
}

TEST(SlabStreamTest, AJobThatNeverStartedStillDeliversItsOutcome) {
  EagerWriter writer;
  SlabStream stream(SlabStreamLimits(), [&] { writer.Drain(); });
  writer.stream = &stream;
  stream.End(Unavailable("no worker"), {});
  ASSERT_TRUE(writer.outcome.has_value());
  EXPECT_EQ(writer.outcome->code(), StatusCode::kUnavailable);
  EXPECT_TRUE(writer.written.empty());
}

// The writer takes one message and its write never completes: the producer may run ahead by
// the buffer, then waits, and gives up after the stall timeout.
TEST(SlabStreamTest, AStalledReaderFailsTheJobAfterTheStallTimeout) {
  const BitVolume volume = testing::RandomVolume({64, 64, 64}, 5, 0.5);
  SlabStreamLimits limits;
  limits.chunk_bytes = 1;
  limits.buffer_bytes = 4096;
  limits.stall_timeout = std::chrono::milliseconds(100);
  int resumes = 0;
  SlabStream* stream_ptr = nullptr;
  int broken = 0;
  SlabStream stream(limits, TakeOneAndHang(&stream_ptr, &resumes), [&] { ++broken; });
  stream_ptr = &stream;
  ASSERT_TRUE(stream.Start(v1::VolumeHeader()).ok());
  Status failed;
  uint32_t x = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (; x < 64 && failed.ok(); ++x) failed = stream.AddSlab(x, SlabOf(volume, x));
  const auto waited = std::chrono::steady_clock::now() - t0;
  EXPECT_EQ(failed.code(), StatusCode::kResourceExhausted) << failed.ToString();
  EXPECT_NE(failed.message().find("read nothing"), std::string::npos);
  EXPECT_LT(x, 64u);  // it stopped early: the buffer, not the volume, bounded the queue
  EXPECT_GE(waited, std::chrono::milliseconds(100));
  EXPECT_EQ(resumes, 1);  // the one write in flight was never completed
  EXPECT_EQ(broken, 1);   // and is to be broken, so that the outcome can follow it
}

// A reader that keeps taking messages, however slowly, is not a stall.
TEST(SlabStreamTest, ASlowButSteadyReaderIsServedToTheEnd) {
  const BitVolume volume = testing::RandomVolume({40, 32, 32}, 9, 0.5);
  SlabStreamLimits limits;
  limits.chunk_bytes = 1;
  limits.buffer_bytes = 1024;
  limits.stall_timeout = std::chrono::milliseconds(200);
  std::atomic<bool> resumed{false};
  SlabStream stream(limits, [&] { resumed = true; });
  std::optional<Status> outcome;
  BitVolume decoded(volume.dims());
  std::thread reader([&] {
    while (!resumed) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    for (;;) {
      v1::VoxelizeResponse message;
      Status status;
      const SlabStream::Step step = stream.Next(&message, &status);
      if (step == SlabStream::Step::kFinish) {
        outcome = status;
        return;
      }
      if (step == SlabStream::Step::kWrite && message.has_runs()) {
        const v1::VoxelRuns& r = message.runs();
        EXPECT_TRUE(DecodeRuns(r.runs().data(), r.runs_size(), r.x_begin(), r.x_end(), &decoded).ok());
      }
      // kWait: the resume would come; polling keeps the test simple.
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });
  ASSERT_TRUE(stream.Start(v1::VolumeHeader()).ok());
  Status s;
  for (uint32_t x = 0; x < volume.dims().x && s.ok(); ++x) s = stream.AddSlab(x, SlabOf(volume, x));
  EXPECT_TRUE(s.ok()) << s.ToString();
  stream.End(s, {});
  reader.join();
  ASSERT_TRUE(outcome.has_value());
  EXPECT_TRUE(outcome->ok());
  EXPECT_TRUE(decoded == volume);
}

TEST(SlabStreamTest, StopWakesAWaitingProducerAndStillDeliversTheOutcome) {
  const BitVolume volume = testing::RandomVolume({64, 64, 64}, 5, 0.5);
  SlabStreamLimits limits;
  limits.chunk_bytes = 1;
  limits.buffer_bytes = 4096;
  limits.stall_timeout = std::chrono::hours(1);
  SlabStream* stream_ptr = nullptr;
  int resumes = 0;
  SlabStream stream(limits, TakeOneAndHang(&stream_ptr, &resumes));
  stream_ptr = &stream;
  Status producer_status;
  std::thread producer([&] {
    (void)stream.Start(v1::VolumeHeader());
    for (uint32_t x = 0; x < 64 && producer_status.ok(); ++x)
      producer_status = stream.AddSlab(x, SlabOf(volume, x));
    stream.End(producer_status, {});
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  stream.Stop();
  producer.join();
  EXPECT_EQ(producer_status.code(), StatusCode::kCancelled);
  // The writer (whose write failed) comes back: queued runs are dropped, the outcome remains.
  v1::VoxelizeResponse message;
  Status outcome;
  ASSERT_EQ(stream.Next(&message, &outcome), SlabStream::Step::kFinish);
  EXPECT_EQ(outcome.code(), StatusCode::kCancelled);
}

}  // namespace
}  // namespace voxel::server
