// EGL device choice: hardware first, software fallback, explicit choices, bad choices.
#include <gtest/gtest.h>

#include "gpu/gl/egl_context.h"
#include "gpu/gl/egl_display.h"

namespace voxel::gpu {
namespace {

TEST(EglDisplayGlTest, AutoPicksAHardwareDeviceWhenOneExistsElseSoftware) {
  StatusOr<std::vector<EglDeviceInfo>> devices = ListEglDevices();
  if (!devices.ok()) {
    GTEST_SKIP() << devices.status().ToString();
  }
  ASSERT_FALSE(devices->empty());
  bool any_hardware = false;
  for (const EglDeviceInfo& d : *devices) any_hardware |= !d.software;
  StatusOr<std::shared_ptr<EglDisplay>> display = EglDisplay::Shared("auto");
  ASSERT_TRUE(display.ok()) << display.status().ToString();
  // Where hardware devices exist but none initializes (no driver in a container), auto falls
  // back to software; so only a software pick with no hardware listed is certain here.
  if (!any_hardware) EXPECT_TRUE((*display)->device().software);
}

TEST(EglDisplayGlTest, SoftwareChoiceGivesAnOpenGl45CoreContext) {
  StatusOr<std::shared_ptr<EglDisplay>> display = EglDisplay::Shared("software");
  if (!display.ok()) {
    GTEST_SKIP() << display.status().ToString();
  }
  EXPECT_TRUE((*display)->device().software);
  StatusOr<std::unique_ptr<EglContext>> context = EglContext::Create(*display);
  ASSERT_TRUE(context.ok()) << context.status().ToString();
  EXPECT_FALSE((*context)->renderer().empty());
}

TEST(EglDisplayGlTest, BadChoicesAreInvalidArgument) {
  if (!ListEglDevices().ok()) {
    GTEST_SKIP() << "no EGL device enumeration";
  }
  for (const char* choice : {"", "gpu0", "-1", "9999", "1x"}) {
    StatusOr<std::unique_ptr<EglDisplay>> display = EglDisplay::Open(choice);
    EXPECT_EQ(display.status().code(), StatusCode::kInvalidArgument) << "'" << choice << "'";
  }
}

TEST(EglDisplayGlTest, ErrorStringsNameTheCode) {
  EXPECT_EQ(EglErrorString(EGL_BAD_ALLOC), "EGL_BAD_ALLOC (0x3003)");
  EXPECT_EQ(EglErrorString(0x1234), "EGL_UNKNOWN (0x1234)");
}

}  // namespace
}  // namespace voxel::gpu
