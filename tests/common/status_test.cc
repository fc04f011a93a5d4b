#include "common/status.h"

#include <string>

#include <gtest/gtest.h>

namespace voxel {
namespace {

TEST(StatusOrTest, HoldsAValueOrAnError) {
  StatusOr<int> seven = 7;
  ASSERT_TRUE(seven.ok());
  EXPECT_EQ(seven.value(), 7);
  StatusOr<int> missing = NotFound("no such thing");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
}

// Made from an OK status it is an error, not an "OK" without a value.
TEST(StatusOrTest, MadeFromAnOkStatusHoldsInternal) {
  StatusOr<std::string> bad = Status::Ok();
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInternal);
}

// value() on an error dies in every build with the status, rather than reading an empty value
// (undefined behaviour in release builds before).
TEST(StatusOrDeathTest, ValueOnAnErrorDiesWithTheStatus) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  StatusOr<std::string> missing = NotFound("no such thing");
  EXPECT_DEATH((void)missing.value(), "StatusOr::value\\(\\) on an error: NOT_FOUND: no such thing");
  EXPECT_DEATH((void)std::move(missing).value(), "no such thing");
}

}  // namespace
}  // namespace voxel
