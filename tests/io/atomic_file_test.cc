#include "io/atomic_file.h"

#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace voxel::io {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed at the end, so that listing it shows exactly what the
// test left behind.
class AtomicFileTest : public testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = testing::TempDir() + "atomic_file_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string PathOf(const std::string& name) const { return (dir_ / name).string(); }
  std::set<std::string> Entries() const {
    std::set<std::string> names;
    for (const fs::directory_entry& entry : fs::directory_iterator(dir_))
      names.insert(entry.path().filename().string());
    return names;
  }
  static std::string ReadAll(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

  fs::path dir_;
};

// The exit tests need the child to share this process's registry: a forked child ("fast"), not
// a re-run of the test binary ("threadsafe"), which would have its own temporaries.
using AtomicFileDeathTest = AtomicFileTest;

TEST_F(AtomicFileTest, CommitReplacesTheTargetAndLeavesNoTemporary) {
  const std::string target = PathOf("out.bin");
  std::ofstream(target) << "old";
  StatusOr<AtomicFile> file = AtomicFile::Create(target);
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  file->Write("new bytes");
  EXPECT_EQ(ReadAll(target), "old");  // nothing visible before the commit
  ASSERT_TRUE(file->Commit().ok());
  EXPECT_EQ(ReadAll(target), "new bytes");
  EXPECT_EQ(Entries(), std::set<std::string>{"out.bin"});
}

TEST_F(AtomicFileTest, DestroyingWithoutCommitRemovesTheTemporary) {
  {
    StatusOr<AtomicFile> file = AtomicFile::Create(PathOf("out.bin"));
    ASSERT_TRUE(file.ok());
    file->Write("half");
    EXPECT_TRUE(fs::exists(file->temp_path()));
  }
  EXPECT_TRUE(Entries().empty());
}

TEST_F(AtomicFileDeathTest, ExitRemovesEveryLiveTemporaryAndNoFinishedFile) {
  GTEST_FLAG_SET(death_test_style, "fast");
  StatusOr<AtomicFile> first = AtomicFile::Create(PathOf("first.raw"));
  StatusOr<AtomicFile> second = AtomicFile::Create(PathOf("second.raw"));
  StatusOr<AtomicFile> done = AtomicFile::Create(PathOf("done.raw"));
  ASSERT_TRUE(first.ok() && second.ok() && done.ok());
  first->Write("partial");
  done->Write("complete");
  ASSERT_TRUE(done->Commit().ok());
  // A moved file keeps its temporary, which stays registered.
  std::optional<AtomicFile> moved(std::move(second).value());
  const std::string first_temp = first->temp_path();
  const std::string moved_temp = moved->temp_path();
  {
    StatusOr<AtomicFile> discarded = AtomicFile::Create(PathOf("discarded.raw"));
    ASSERT_TRUE(discarded.ok());
  }
  ASSERT_EQ(Entries().size(), 3u);  // done.raw and the two live temporaries

  EXPECT_EXIT(RemoveTemporariesAndExit(130, "voxelize: interrupted\n"),
              testing::ExitedWithCode(130), "^voxelize: interrupted\n$");

  EXPECT_FALSE(fs::exists(first_temp));
  EXPECT_FALSE(fs::exists(moved_temp));
  EXPECT_EQ(Entries(), std::set<std::string>{"done.raw"});
  EXPECT_EQ(ReadAll(PathOf("done.raw")), "complete");
}

// Threads create, write, commit and drop files as fast as they can while another thread ends the
// process: whatever instant the exit lands on, no temporary may survive it (a temporary created
// or committed after the sweep would). Repeated, as the instant varies.
TEST_F(AtomicFileDeathTest, ExitDuringConcurrentWritesLeavesNoTemporary) {
  GTEST_FLAG_SET(death_test_style, "fast");
  constexpr int kRepeats = 20;
  constexpr int kWriters = 4;
  for (int repeat = 0; repeat < kRepeats; ++repeat) {
    const std::string prefix = PathOf("r" + std::to_string(repeat) + "_");
    auto run_then_exit = [&] {
      std::atomic<int> files{0};
      std::vector<std::thread> writers;
      for (int w = 0; w < kWriters; ++w) {
        writers.emplace_back([&, w] {
          for (int n = 0;; ++n) {
            const std::string name = prefix + std::to_string(w) + "_" + std::to_string(n % 8);
            StatusOr<AtomicFile> file = AtomicFile::Create(name);
            if (!file.ok()) continue;
            file->Write(std::string(4096, 'v'));
            if (n % 2 == 0) (void)file->Commit();
            ++files;
          }
        });
      }
      // Let the writers get going, so that the exit lands among them.
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
      while (files < 50 * (repeat + 1) && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::microseconds(100));
      RemoveTemporariesAndExit(143, "");
    };
    EXPECT_EXIT(run_then_exit(), testing::ExitedWithCode(143), "");
    for (const std::string& name : Entries())
      ASSERT_EQ(name.find(".tmp-"), std::string::npos) << "left after repeat " << repeat << ": " << name;
  }
}

}  // namespace
}  // namespace voxel::io
