#include "server/logging.h"

#include <cstdio>
#include <cstring>
#include <string_view>

#include <memory>

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include "common/json_dump.h"

namespace voxel::server {
namespace {

// %* in the pattern: the message as the inside of a JSON string. Messages carry client text
// (labels, Draco's errors), so quoting must not be left to luck.
class JsonEscapedMessage final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&,
              spdlog::memory_buf_t& dest) override {
    const std::string quoted = DumpJson(nlohmann::json(std::string(msg.payload.data(), msg.payload.size())));
    dest.append(quoted.data() + 1, quoted.data() + quoted.size() - 1);  // without the quotes
  }
  std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<JsonEscapedMessage>();
  }
};

// %* in the text pattern: the message with control characters escaped (\n, \r, \t, \xNN), so
// that text from a client (a label with a newline) cannot forge a log line.
class TextEscapedMessage final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&,
              spdlog::memory_buf_t& dest) override {
    for (const char c : std::string_view(msg.payload.data(), msg.payload.size())) {
      const unsigned char u = static_cast<unsigned char>(c);
      if (u >= 0x20 && u != 0x7f) {
        dest.push_back(c);
        continue;
      }
      const char* named = c == '\n' ? "\\n" : c == '\r' ? "\\r" : c == '\t' ? "\\t" : nullptr;
      char hex[8];
      if (named == nullptr) {
        std::snprintf(hex, sizeof hex, "\\x%02x", u);
        named = hex;
      }
      dest.append(named, named + std::strlen(named));
    }
  }
  std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<TextEscapedMessage>();
  }
};

}  // namespace

Status ConfigureLogging(const std::string& level_name, LogFormat format) {
  const spdlog::level::level_enum level = spdlog::level::from_str(level_name);
  if (level == spdlog::level::off && level_name != "off")
    return InvalidArgument("log level: unknown '" + level_name + "'");
  auto logger = std::make_shared<spdlog::logger>(
      "voxelizer", std::make_shared<spdlog::sinks::stderr_sink_mt>());
  // JSON lines carry UTC times (with a Z), text lines local ones for people reading them.
  auto formatter = std::make_unique<spdlog::pattern_formatter>(
      format == LogFormat::kJson ? spdlog::pattern_time_type::utc
                                 : spdlog::pattern_time_type::local);
  if (format == LogFormat::kJson) {
    formatter->add_flag<JsonEscapedMessage>('*').set_pattern(
        R"({"time":"%Y-%m-%dT%H:%M:%S.%fZ","level":"%l","thread":%t,"msg":"%*"})");
  } else {
    formatter->add_flag<TextEscapedMessage>('*').set_pattern("%Y-%m-%d %H:%M:%S.%e %^%L%$ [%t] %*");
  }
  logger->set_formatter(std::move(formatter));
  logger->set_level(level);
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(std::move(logger));
  return Status::Ok();
}

}  // namespace voxel::server
