#include "client/cli/file_plan.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace voxel::client {
namespace {

namespace fs = std::filesystem;

class FilePlanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("file_plan_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "in" / "sub");
    fs::create_directories(root_ / "in" / ".git");
    Touch("in/b.obj");
    Touch("in/a.STL");
    Touch("in/notes.txt");
    Touch("in/sub/c.ply");
    Touch("in/.git/d.obj");
    Touch("in/.hidden.obj");
  }
  void TearDown() override { fs::remove_all(root_); }
  void Touch(const std::string& relative) { std::ofstream(root_ / relative) << "x"; }
  std::string Path(const std::string& relative) const { return (root_ / relative).string(); }

  fs::path root_;
};

TEST_F(FilePlanTest, FolderIsSearchedRecursivelyInNameOrderAndOutputsKeepItsLayout) {
  PlanRequest request;
  request.inputs = {Path("in")};
  request.out_dir = Path("out");
  request.formats = {io::VolumeFormat::kBinvox, io::VolumeFormat::kPng};
  StatusOr<std::vector<PlannedFile>> plan = PlanFiles(request);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  ASSERT_EQ(plan->size(), 4u) << "hidden files and folders are left out";
  EXPECT_EQ((*plan)[0].input, Path("in/a.STL"));
  EXPECT_EQ((*plan)[1].input, Path("in/b.obj"));
  EXPECT_EQ((*plan)[2].input, Path("in/notes.txt"));
  EXPECT_EQ((*plan)[3].input, Path("in/sub/c.ply"));
  EXPECT_TRUE((*plan)[0].refused.ok());
  EXPECT_EQ((*plan)[2].refused.code(), StatusCode::kInvalidArgument);
  EXPECT_NE((*plan)[2].refused.message().find("'.txt'"), std::string::npos);
  ASSERT_EQ((*plan)[3].outputs.size(), 2u);
  EXPECT_EQ((*plan)[3].outputs[0].path, Path("out/sub/c.binvox"));
  EXPECT_EQ((*plan)[3].outputs[1].path, Path("out/sub/c.png"));
  EXPECT_TRUE(fs::is_directory(Path("out")));
}

TEST_F(FilePlanTest, SkipExistingSkipsOnlyFilesWhoseOutputsAllExist) {
  fs::create_directories(root_ / "out");
  Touch("out/b.binvox");
  Touch("out/b.png");
  Touch("out/a.binvox");  // a.png is missing
  PlanRequest request;
  request.inputs = {Path("in/a.STL"), Path("in/b.obj")};
  request.out_dir = Path("out");
  request.formats = {io::VolumeFormat::kBinvox, io::VolumeFormat::kPng};
  request.skip_existing = true;
  StatusOr<std::vector<PlannedFile>> plan = PlanFiles(request);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_FALSE((*plan)[0].skipped);
  EXPECT_TRUE((*plan)[1].skipped);
  request.skip_existing = false;
  plan = PlanFiles(request);
  ASSERT_TRUE(plan.ok());
  EXPECT_FALSE((*plan)[1].skipped);
}

TEST_F(FilePlanTest, MissingInputIsRefusedAndCollidingOutputsAreAnError) {
  PlanRequest request;
  request.inputs = {Path("in/missing.obj")};
  request.outputs = {Path("x.nrrd")};
  request.formats = {io::VolumeFormat::kNrrd};
  StatusOr<std::vector<PlannedFile>> plan = PlanFiles(request);
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ((*plan)[0].refused.code(), StatusCode::kNotFound);

  Touch("in/sub/b.obj");
  PlanRequest collide;
  collide.inputs = {Path("in/b.obj"), Path("in/sub/b.obj")};
  collide.out_dir = Path("out");
  collide.formats = {io::VolumeFormat::kVox};
  plan = PlanFiles(collide);
  ASSERT_FALSE(plan.ok());
  EXPECT_NE(plan.status().message().find("both write"), std::string::npos);
}

}  // namespace
}  // namespace voxel::client
