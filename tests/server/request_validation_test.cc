#include "server/request_validation.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace voxel::server {
namespace {

void ExpectInvalid(const RequestOptions& options, const std::string& field) {
  StatusOr<ValidatedOptions> v = ValidateOptions(options, RequestLimits{});
  ASSERT_FALSE(v.ok()) << field;
  EXPECT_EQ(v.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(v.status().message().rfind(field, 0), 0u) << v.status().message();
}

RequestOptions WithResolution(uint32_t r) {
  RequestOptions o;
  o.resolution = r;
  return o;
}

TEST(RequestValidationTest, ResolutionZeroAndOverTheLimitNameResolution) {
  ExpectInvalid(WithResolution(0), "options.resolution");
  ExpectInvalid(WithResolution(4097), "options.resolution");
  ExpectInvalid(WithResolution(std::numeric_limits<uint32_t>::max()), "options.resolution");
  EXPECT_TRUE(ValidateOptions(WithResolution(4096), RequestLimits{}).ok());
}

TEST(RequestValidationTest, ExactlyOneOfResolutionAndVoxelSize) {
  RequestOptions both = WithResolution(8);
  both.voxel_size = 0.5;
  ExpectInvalid(both, "options.resolution");
  RequestOptions size;
  size.voxel_size = 0.5;
  EXPECT_TRUE(ValidateOptions(size, RequestLimits{}).ok());
  for (double bad : {-1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    size.voxel_size = bad;
    ExpectInvalid(size, "options.voxel_size");
  }
}

TEST(RequestValidationTest, BoundsMustBeFiniteAndOrdered) {
  RequestOptions o = WithResolution(8);
  o.bounds = Box3{{0, 0, 0}, {1, 0, 1}, false};
  ExpectInvalid(o, "options.bounds");
  o.bounds = Box3{{0, 0, 0}, {1, std::nan(""), 1}, false};
  ExpectInvalid(o, "options.bounds");
  o.bounds = Box3{{0, 0, 0}, {1, 1, 1}, false};
  EXPECT_TRUE(ValidateOptions(o, RequestLimits{}).ok());
}

TEST(RequestValidationTest, UnknownEnumValuesNameTheirField) {
  for (auto [set, field] : std::vector<std::pair<int RequestOptions::*, std::string>>{
           {&RequestOptions::mode, "options.mode"},
           {&RequestOptions::method, "options.method"},
           {&RequestOptions::vote, "options.vote"},
           {&RequestOptions::grouping, "options.grouping"}}) {
    RequestOptions o = WithResolution(8);
    o.*set = 99;
    ExpectInvalid(o, field);
  }
}

TEST(RequestValidationTest, PaddingAndLabelLimits) {
  RequestOptions o = WithResolution(8);
  o.padding = 5000;
  ExpectInvalid(o, "options.padding");
  o.padding = 1;
  o.label = std::string(kMaxLabelBytes + 1, 'x');
  ExpectInvalid(o, "options.label");
}

TEST(RequestValidationTest, ValidOptionsMapToTheEngine) {
  RequestOptions o = WithResolution(32);
  o.mode = 2;
  o.method = 1;
  o.vote = 1;
  o.grouping = 1;
  o.disable_batching = true;
  o.cubic = true;
  o.padding = 2;
  StatusOr<ValidatedOptions> v = ValidateOptions(o, RequestLimits{512, 1000000});
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ(v->engine.mode, gpu::Mode::kSolidAndSurface);
  EXPECT_EQ(v->engine.method, gpu::Method::kTraditional);
  EXPECT_EQ(v->engine.vote, gpu::Vote::kPlain);
  EXPECT_EQ(v->engine.grouping, gpu::Grouping::kComponents);
  EXPECT_FALSE(v->engine.batching);
  EXPECT_TRUE(v->grid.cubic);
  EXPECT_EQ(v->grid.padding, 2u);
  EXPECT_EQ(v->grid.max_dim, 512u);
  EXPECT_EQ(v->grid.max_voxels, 1000000u);
}

TEST(RequestValidationTest, VotesMapByTheirProtoNumbers) {
  // VOTE_LEAK_AWARE = 0 (the default), VOTE_PLAIN = 1, VOTE_WINDING = 2; 3 and above, and
  // negative values, are unknown.
  const std::pair<int, gpu::Vote> votes[] = {
      {0, gpu::Vote::kLeakAware}, {1, gpu::Vote::kPlain}, {2, gpu::Vote::kWinding}};
  for (const auto& [number, vote] : votes) {
    RequestOptions o = WithResolution(8);
    o.vote = number;
    StatusOr<ValidatedOptions> v = ValidateOptions(o, RequestLimits{});
    ASSERT_TRUE(v.ok()) << number << ": " << v.status().ToString();
    EXPECT_EQ(v->engine.vote, vote) << number;
  }
  EXPECT_EQ(ValidateOptions(WithResolution(8), RequestLimits{})->engine.vote, gpu::Vote::kLeakAware)
      << "an unset vote is the leak-aware vote";
  for (int bad : {3, -1}) {
    RequestOptions o = WithResolution(8);
    o.vote = bad;
    ExpectInvalid(o, "options.vote");
  }
}

TEST(RequestValidationTest, GridOverTheVoxelLimitIsResourceExhausted) {
  StatusOr<ValidatedOptions> v = ValidateOptions(WithResolution(200), RequestLimits{4096, 1000});
  ASSERT_TRUE(v.ok());
  Box3 box{{0, 0, 0}, {1, 1, 1}, false};
  StatusOr<Grid> grid = FitRequestGrid(box, v.value());
  ASSERT_FALSE(grid.ok());
  EXPECT_EQ(grid.status().code(), StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace voxel::server
