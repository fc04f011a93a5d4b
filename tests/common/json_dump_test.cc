#include "common/json_dump.h"

#include <string>

#include <gtest/gtest.h>

namespace voxel {
namespace {

TEST(JsonDumpTest, InvalidUtf8IsReplacedNotThrown) {
  // A file name as Linux allows it: Latin-1 bytes, not UTF-8.
  const std::string latin1 = "caf\xe9.obj";
  std::string text;
  ASSERT_NO_THROW(text = DumpJson(nlohmann::json{{"input", latin1}}));
  EXPECT_EQ(text, "{\"input\":\"caf\xef\xbf\xbd.obj\"}");
  EXPECT_TRUE(nlohmann::json::accept(text));
}

TEST(JsonDumpTest, ControlCharactersAndQuotesAreEscaped) {
  const std::string forged = "a\"b\\c\nd\x01";
  const std::string text = DumpJson(nlohmann::json(forged));
  EXPECT_EQ(text, "\"a\\\"b\\\\c\\nd\\u0001\"");
  EXPECT_EQ(nlohmann::json::parse(text).get<std::string>(), forged);
}

TEST(JsonDumpTest, OrderedKeysAndIndentAndThousandths) {
  const nlohmann::ordered_json j = {{"z", 1}, {"a", Thousandths(2.0 / 3.0)}};
  EXPECT_EQ(DumpJson(j), "{\"z\":1,\"a\":0.667}");
  EXPECT_EQ(DumpJson(j, 2), "{\n  \"z\": 1,\n  \"a\": 0.667\n}");
}

}  // namespace
}  // namespace voxel
