// Text logs carry client text (labels): control characters are escaped, so a label with a
// newline cannot forge a log line.
#include "server/logging.h"

#include <string>

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

namespace voxel::server {
namespace {

std::string LoggedText(LogFormat format, const std::string& label) {
  EXPECT_TRUE(ConfigureLogging("info", format).ok());
  ::testing::internal::CaptureStderr();
  spdlog::info("job=7 admitted: label='{}'", label);
  spdlog::default_logger()->flush();
  const std::string text = ::testing::internal::GetCapturedStderr();
  EXPECT_TRUE(ConfigureLogging("warn", LogFormat::kText).ok());  // as the other tests expect
  return text;
}

TEST(LoggingTest, TextLinesEscapeControlCharactersOfClientText) {
  const std::string text =
      LoggedText(LogFormat::kText, "cow\n2026-12-18 00:00:00.000 E [1] job=8 forged\r\x01");
  EXPECT_EQ(text.find('\n'), text.size() - 1) << text;  // one line
  EXPECT_NE(text.find("label='cow\\n2026-12-18 00:00:00.000 E [1] job=8 forged\\r\\x01'"),
            std::string::npos)
      << text;
}

TEST(LoggingTest, JsonLinesStayOneLineToo) {
  const std::string text = LoggedText(LogFormat::kJson, "cow\nforged");
  EXPECT_EQ(text.find('\n'), text.size() - 1) << text;
  EXPECT_NE(text.find("cow\\nforged"), std::string::npos) << text;
}

}  // namespace
}  // namespace voxel::server
