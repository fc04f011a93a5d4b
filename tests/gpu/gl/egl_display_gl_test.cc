// EGL device choice: hardware first, software fallback, explicit choices, bad choices, one
// shared display per device.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <thread>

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

// "software", its index and (with no hardware listed) "auto" name one device: one EGLDisplay
// object, initialized once; once the last owner lets go, the next choice opens it afresh.
TEST(EglDisplayGlTest, SharedDisplaysAreOnePerDeviceWhicheverChoiceNamesIt) {
  StatusOr<std::vector<EglDeviceInfo>> devices = ListEglDevices();
  if (!devices.ok()) {
    GTEST_SKIP() << devices.status().ToString();
  }
  const auto software = std::find_if(devices->begin(), devices->end(),
                                     [](const EglDeviceInfo& d) { return d.software; });
  if (software == devices->end()) {
    GTEST_SKIP() << "no software EGL device listed";
  }
  const bool any_hardware = std::any_of(devices->begin(), devices->end(),
                                        [](const EglDeviceInfo& d) { return !d.software; });
  {
    StatusOr<std::shared_ptr<EglDisplay>> by_name = EglDisplay::Shared("software");
    ASSERT_TRUE(by_name.ok()) << by_name.status().ToString();
    StatusOr<std::shared_ptr<EglDisplay>> by_index = EglDisplay::Shared(std::to_string(software->index));
    ASSERT_TRUE(by_index.ok()) << by_index.status().ToString();
    EXPECT_EQ(by_name->get(), by_index->get());
    EXPECT_EQ((*by_index)->device().index, software->index);
    if (!any_hardware) {
      StatusOr<std::shared_ptr<EglDisplay>> by_auto = EglDisplay::Shared("auto");
      ASSERT_TRUE(by_auto.ok()) << by_auto.status().ToString();
      EXPECT_EQ(by_auto->get(), by_name->get());
      EXPECT_EQ(by_name->use_count(), 3);
    }
    EXPECT_EQ(by_name->use_count(), 2);
  }
  // Terminated with its last owner; a later choice initializes the device again and works.
  StatusOr<std::shared_ptr<EglDisplay>> again = EglDisplay::Shared(std::to_string(software->index));
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ(again->use_count(), 1);
  StatusOr<std::unique_ptr<EglContext>> context = EglContext::Create(*again);
  ASSERT_TRUE(context.ok()) << context.status().ToString();
}

// The last owner letting go while another thread asks for the device: whichever wins, the
// display the asker gets is initialized (a context can be made on it). Repeated, on two threads.
TEST(EglDisplayGlTest, ReleaseRacingANewOwnerNeverLeavesATerminatedDisplay) {
  if (!EglDisplay::Shared("software").ok()) {
    GTEST_SKIP() << "no software EGL device";
  }
  std::atomic<int> failures{0};
  auto churn = [&failures] {
    for (int i = 0; i < 25; ++i) {
      StatusOr<std::shared_ptr<EglDisplay>> display = EglDisplay::Shared("software");
      StatusOr<std::unique_ptr<EglContext>> context =
          display.ok() ? EglContext::Create(*display) : StatusOr<std::unique_ptr<EglContext>>(display.status());
      if (!context.ok()) {
        std::fprintf(stderr, "round %d: %s\n", i, context.status().ToString().c_str());
        ++failures;
      }
    }
  };
  std::thread a(churn), b(churn);
  a.join();
  b.join();
  EXPECT_EQ(failures.load(), 0);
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
