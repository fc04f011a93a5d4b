// What GL errors mean for a job: a lost device or its memory running out is worth a new
// context and a retry (UNAVAILABLE); GL_INVALID_* is a bug of ours that no retry fixes
// (INTERNAL). Every pending error is read, so none is left for the next check.
#include "gpu/gl/gl_objects.h"

#include <gtest/gtest.h>

#include "gpu/gl/gl_slice_backend.h"

namespace voxel::gpu {
namespace {

TEST(GlErrorsTest, ALostDeviceIsUnavailableAndAMisuseIsInternal) {
  EXPECT_TRUE(GlErrorsStatus({}, "nothing").ok());
  const Status misuse = GlErrorsStatus({GL_INVALID_VALUE}, "drawing");
  EXPECT_EQ(misuse.code(), StatusCode::kInternal);
  EXPECT_EQ(misuse.message(), "GL: GL_INVALID_VALUE (0x0501) during drawing");
  EXPECT_EQ(GlErrorsStatus({GL_INVALID_OPERATION, GL_INVALID_ENUM}, "x").code(), StatusCode::kInternal);
  const Status lost = GlErrorsStatus({GL_INVALID_ENUM, GL_OUT_OF_MEMORY}, "readback");
  EXPECT_EQ(lost.code(), StatusCode::kUnavailable);
  EXPECT_EQ(lost.message(), "GL: GL_INVALID_ENUM (0x0500), GL_OUT_OF_MEMORY (0x0505) during readback");
  EXPECT_EQ(GlErrorsStatus({GL_CONTEXT_LOST}, "x").code(), StatusCode::kUnavailable);
}

TEST(GlErrorsTest, PendingErrorsAreTakenAndMisuseIsInternal) {
  StatusOr<std::unique_ptr<GlSliceBackend>> backend = GlSliceBackend::Create("software");
  if (!backend.ok()) GTEST_SKIP() << backend.status().ToString();
  ASSERT_TRUE(CheckGlError("setup").ok());
  // Mesa keeps the first error until it is read (drivers with one flag per kind keep more).
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1u << 30, 0);  // index over the binding points
  glEnable(GLenum(0x1234));                                  // no such capability
  const Status status = CheckGlError("misuse");
  EXPECT_EQ(status.code(), StatusCode::kInternal) << status.ToString();
  EXPECT_NE(status.message().find("GL_INVALID_VALUE"), std::string::npos) << status.ToString();
  EXPECT_TRUE(CheckGlError("after").ok()) << "an error was left for the next check";
}

}  // namespace
}  // namespace voxel::gpu
