#include "server/server_config.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <set>
#include <sstream>
#include <string_view>

#include <CLI/CLI.hpp>

namespace voxel::server {
namespace {

constexpr char kDescription[] =
    R"(Serves voxelizer.v1.Voxelizer over gRPC, with grpc.health.v1 health and server reflection.

Settings come from four layers, each overriding the one before:
  1. the defaults below;
  2. a config file, --config FILE (or VOXELIZER_CONFIG=FILE): TOML-style "key = value" lines,
     the keys being the flags without "--", e.g. queue-capacity = 32, max-upload-bytes = "64M";
  3. environment variables VOXELIZER_<FLAG>, e.g. VOXELIZER_QUEUE_CAPACITY=32;
  4. flags on the command line, as --flag value or --flag=value.
Every value of every layer is checked; --print-config shows what the four add up to.)";

constexpr char kFooter[] = "Sizes (S) take an optional K, M or G suffix (powers of 1024).";

constexpr uint64_t kNoMax = std::numeric_limits<uint64_t>::max();

// Decimal digits only, with an optional K, M or G suffix (powers of 1024) where allow_suffix.
// Not CLI11's own integer conversion nor CLI::AsSizeValue: both use strtoull with base 0, which
// reads "-1" as 2^64-1, "010" as 8 and "0x10" as 16 (and AsSizeValue "K" alone as 1024).
std::optional<uint64_t> ParseUint64(std::string_view text, bool allow_suffix) {
  if (text.empty() || !std::isdigit(static_cast<unsigned char>(text[0]))) return std::nullopt;
  uint64_t scale = 1;
  if (allow_suffix) {
    switch (std::toupper(static_cast<unsigned char>(text.back()))) {
      case 'K': scale = uint64_t(1) << 10; break;
      case 'M': scale = uint64_t(1) << 20; break;
      case 'G': scale = uint64_t(1) << 30; break;
      default: break;
    }
    if (scale != 1) text.remove_suffix(1);
  }
  const std::string digits(text);
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(digits.c_str(), &end, 10);
  if (digits.empty() || errno != 0 || *end != '\0') return std::nullopt;
  if (v > std::numeric_limits<uint64_t>::max() / scale) return std::nullopt;
  return uint64_t(v) * scale;
}

// The shortest spelling ParseUint64(_, true) reads back: 256M, 8G, 1000.
std::string FormatSize(uint64_t v) {
  for (const auto& [shift, suffix] : {std::pair{30, 'G'}, {20, 'M'}, {10, 'K'}})
    if (v != 0 && v % (uint64_t(1) << shift) == 0) return std::to_string(v >> shift) + suffix;
  return std::to_string(v);
}

// A transform: an unsigned integer in [min, max], rewritten in plain decimal for CLI11 to store.
// On error "needs <what> in [min, max], got '...'".
CLI::Validator Unsigned(uint64_t min, uint64_t max, bool sizes = false,
                        std::string what = "an integer") {
  return CLI::Validator(
      [=](std::string& v) -> std::string {
        if (const std::optional<uint64_t> n = ParseUint64(v, sizes); n && *n >= min && *n <= max) {
          v = std::to_string(*n);
          return {};
        }
        return "needs " + what + " " +
               (max == kNoMax ? ">= " + std::to_string(min)
                              : "in [" + std::to_string(min) + ", " + std::to_string(max) + "]") +
               (sizes ? " (K/M/G suffix allowed)" : "") + ", got '" + v + "'";
      },
      "");
}

CLI::Validator Check(std::function<bool(const std::string&)> ok, std::string want) {
  return CLI::Validator(
      [ok = std::move(ok), want = std::move(want)](std::string& v) -> std::string {
        return ok(v) ? std::string() : want + ", got '" + v + "'";
      },
      "");
}

CLI::Validator OneOf(std::vector<std::string> allowed) {
  std::string want = "must be ";
  for (size_t i = 0; i < allowed.size(); ++i)
    want += (i == 0 ? "" : i + 1 == allowed.size() ? " or " : ", ") + allowed[i];
  return Check([allowed](const std::string& v) {
    return std::find(allowed.begin(), allowed.end(), v) != allowed.end();
  }, want);
}

const CLI::Validator kHostPort =
    Check([](const std::string& v) { return v.find(':') != std::string::npos; }, "needs host:port");
const CLI::Validator kPath =
    Check([](const std::string& v) { return !v.empty(); }, "needs a file path");

// Lays the options out as the old hand-written usage did: "-h, --help" (the spelling
// tests/deploy/check_manifests.py reads), the value's name, the meaning, then the default.
class UsageFormatter : public CLI::Formatter {
 public:
  static constexpr size_t kNameWidth = 29;
  static constexpr size_t kLineWidth = 100;

  std::string make_help(const CLI::App* app, std::string name,
                        CLI::AppFormatMode mode) const override {
    return make_usage(app, name) + "\n" + make_description(app) + "\n" + make_groups(app, mode) +
           "\n" + make_footer(app);
  }
  std::string make_group(std::string group, bool positional,
                         std::vector<const CLI::Option*> options) const override {
    std::string out = group + ":\n";  // make_groups puts a blank line between groups
    for (const CLI::Option* option : options) out += make_option(option, positional);
    return out;
  }
  std::string make_option_name(const CLI::Option* opt, bool positional) const override {
    std::string name = CLI::Formatter::make_option_name(opt, positional);
    if (const size_t comma = name.find(','); comma != std::string::npos)
      name.insert(comma + 1, " ");
    return name;
  }
  std::string make_option_opts(const CLI::Option* opt) const override {
    return opt->get_type_size() == 0 ? std::string() : " " + opt->get_type_name();
  }
  // The meaning, then the default, on a line of its own where it would make the last too long.
  std::string make_option_desc(const CLI::Option* opt) const override {
    const std::string& text = opt->get_description();
    if (opt->get_default_str().empty()) return text;
    const std::string suffix = "(default " + opt->get_default_str() + ")";
    const size_t last_line = text.size() - (text.rfind('\n') + 1);
    return text + (kNameWidth + last_line + 1 + suffix.size() > kLineWidth ? "\n" : " ") + suffix;
  }
};

std::string EnvName(const CLI::Option* option) {
  std::string name = "VOXELIZER_";
  for (const char c : option->get_single_name())
    name += c == '-' ? '_' : char(std::toupper(static_cast<unsigned char>(c)));
  return name;
}

bool StartsWith(std::string_view text, std::string_view prefix) {
  return text.substr(0, prefix.size()) == prefix;
}

// A CLI::App whose options are bound to the fields of one ServerConfig: parsing a command line
// or feeding an option one value writes the field. The settings are its configurable options
// (all but --config, --print-config and --help); each option's default is the field's value
// when the App is made.
class Flags {
 public:
  explicit Flags(ServerConfig* config);

  Status ParseCommandLine(const std::vector<std::string>& args);
  Status ApplyFile(const std::string& path, const std::string& named_by);
  Status ApplyEnvironment(const EnvLookup& env);

  std::string Usage() const { return app_.help(); }
  std::string SettingsFile();

 private:
  // Gives `option` one value, checked and stored as if it came from the command line; errors
  // name `source` instead of the flag.
  Status Feed(CLI::Option* option, const std::string& value, const std::string& source);
  std::string Describe(const CLI::ParseError& e) const;
  std::vector<CLI::Option*> Settings() {
    return app_.get_options([](CLI::Option* o) { return o->get_configurable(); });
  }

  ServerConfig* config_;
  CLI::App app_{kDescription, "voxelizer-server"};
};

Flags::Flags(ServerConfig* config) : config_(config) {
  ServerConfig& c = *config;
  app_.formatter(std::make_shared<UsageFormatter>());
  app_.get_formatter()->column_width(UsageFormatter::kNameWidth);
  app_.footer(kFooter);
  app_.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);

  const auto count = [](uint64_t v) { return std::to_string(v); };
  const auto group = [this](const char* name) { app_.option_defaults()->group(name); };

  group("Config file and help");
  app_.set_help_flag("-h,--help", "show this help");
  app_.add_option("--config", c.config_file,
                  "read settings from this file (see above); also VOXELIZER_CONFIG")
      ->type_name("FILE")->check(kPath)->configurable(false);
  app_.add_flag("--print-config", c.print_config,
                "print the settings the layers add up to, as a config file, and exit")
      ->configurable(false);

  group("Serving");
  app_.add_option("--listen", c.listen,
                  "host:port to serve on; port 0 picks a free one (see --port-file)")
      ->type_name("ADDR")->check(kHostPort)->default_str(c.listen);
  app_.add_option("--port-file", c.port_file, "write the bound port to PATH once serving")
      ->type_name("PATH")->default_str(c.port_file);
  app_.add_option("--metrics-listen", c.metrics_listen,
                  "serve Prometheus metrics on http://ADDR/metrics; unset: none")
      ->type_name("ADDR")->check(kHostPort)->default_str(c.metrics_listen);
  app_.add_option_function<uint64_t>(
          "--drain-timeout-ms",
          [config](uint64_t ms) { config->drain_timeout = std::chrono::milliseconds(ms); },
          "on SIGTERM/SIGINT, time in-flight calls get")
      ->type_name("MS")->transform(Unsigned(0, 24ull * 3600 * 1000, false, "milliseconds"))
      ->default_str(count(uint64_t(c.drain_timeout.count())));
  app_.add_option("--reply-buffer-bytes", c.reply_buffer_bytes,
                  "encoded reply a worker may queue ahead of a slow client")
      ->type_name("S")->transform(Unsigned(1, kNoMax, true))
      ->default_str(FormatSize(c.reply_buffer_bytes));
  app_.add_option_function<uint64_t>(
          "--reply-stall-ms",
          [config](uint64_t ms) { config->reply_stall_timeout = std::chrono::milliseconds(ms); },
          "a job whose client reads nothing this long while its reply\n"
          "buffer is full fails RESOURCE_EXHAUSTED, freeing the worker")
      ->type_name("MS")->transform(Unsigned(1, 24ull * 3600 * 1000, false, "milliseconds"))
      ->default_str(count(uint64_t(c.reply_stall_timeout.count())));
  app_.add_option_function<uint64_t>(
          "--upload-idle-ms",
          [config](uint64_t ms) { config->upload_idle_timeout = std::chrono::milliseconds(ms); },
          "a call whose client sends nothing this long during its upload\n"
          "is cancelled, freeing its stream and memory")
      ->type_name("MS")->transform(Unsigned(1, 24ull * 3600 * 1000, false, "milliseconds"))
      ->default_str(count(uint64_t(c.upload_idle_timeout.count())));
  app_.add_option_function<uint64_t>(
          "--max-call-ms",
          [config](uint64_t ms) { config->max_call_time = std::chrono::milliseconds(ms); },
          "a Voxelize call still running after this long (upload to\n"
          "summary) ends DEADLINE_EXCEEDED, whatever its client's deadline")
      ->type_name("MS")->transform(Unsigned(1, 7ull * 24 * 3600 * 1000, false, "milliseconds"))
      ->default_str(count(uint64_t(c.max_call_time.count())));
  app_.add_option("--decode-threads", c.decode_threads,
                  "threads that decode uploaded meshes (never gRPC's)")
      ->type_name("N")->transform(Unsigned(1, 256))->default_str(count(c.decode_threads));
  app_.add_option("--decode-queue", c.decode_queue,
                  "finished uploads that may wait for a decode thread")
      ->type_name("N")->transform(Unsigned(1, 1 << 20))->default_str(count(c.decode_queue));

  group("TLS and bearer tokens");
  app_.add_option("--tls-cert", c.tls.cert,
                  "serve TLS with this PEM certificate chain (with --tls-key)")
      ->type_name("PATH")->check(kPath)->default_str(c.tls.cert);
  app_.add_option("--tls-key", c.tls.key, "the PEM private key of --tls-cert")
      ->type_name("PATH")->check(kPath)->default_str(c.tls.key);
  app_.add_option("--tls-client-ca", c.tls.client_ca,
                  "mutual TLS: require client certificates signed by these CAs")
      ->type_name("PATH")->check(kPath)->default_str(c.tls.client_ca);
  app_.add_option("--tls-reload-seconds", c.tls.reload_seconds,
                  "re-read the TLS files this often, for renewed certificates\n"
                  "without a restart; 0 reads them once")
      ->type_name("N")->transform(Unsigned(0, 86400, false, "seconds"))
      ->default_str(count(c.tls.reload_seconds));
  app_.add_option("--auth-token-file", c.auth_token_file,
                  "require \"authorization: Bearer <token>\" on every Voxelizer call,\n"
                  "tokens one per line; re-read when the file changes (health and\n"
                  "reflection stay open)")
      ->type_name("PATH")->check(kPath)->default_str(c.auth_token_file);

  group("Workers and backend");
  app_.add_option("--workers", c.workers, "worker threads, one GPU context each; 1-256")
      ->type_name("N")->transform(Unsigned(1, 256))->default_str(count(c.workers));
  app_.add_option("--queue-capacity", c.queue_capacity, "jobs admitted beyond the running ones")
      ->type_name("N")->transform(Unsigned(0, 1'000'000))->default_str(count(c.queue_capacity));
  app_.add_option_function<std::string>(
          "--backend",
          [config](const std::string& v) {
            config->backend.kind = gpu::ParseBackendKind(v).value();  // checked below
          },
          "auto (GL on a hardware EGL device, else CPU) | gl | cpu\n"
          "(gl also takes a software device)")
      ->type_name("B")
      ->check(Check([](const std::string& v) { return gpu::ParseBackendKind(v).ok(); },
                    "must be auto, gl or cpu"))
      ->default_str(c.backend.kind == gpu::BackendKind::kGl    ? "gl"
                    : c.backend.kind == gpu::BackendKind::kCpu ? "cpu"
                                                               : "auto");
  app_.add_option("--egl-device", c.backend.egl_device,
                  "auto | hardware | software | an eglQueryDevicesEXT index | all\n"
                  "(workers round-robin over the hardware devices) | a list 0,2")
      ->type_name("D")
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            const Status parsed = gpu::ParseEglDeviceChoice(v).status();
            const std::string& why = parsed.message();  // "egl_device: ..."
            return parsed.ok() ? std::string() : why.substr(why.find(": ") + 2);
          },
          ""))
      ->default_str(c.backend.egl_device);
  app_.add_option("--cpu-threads", c.backend.cpu_threads,
                  "CPU backend threads per worker; 0 = all cores")
      ->type_name("N")->transform(Unsigned(0, 1024))->default_str(count(c.backend.cpu_threads));
  app_.add_option("--warmup-resolution", c.warmup_resolution,
                  "before serving, each worker voxelizes a built-in sphere at up to\n"
                  "N^3 (halved until it fits what a worker keeps between jobs), so\n"
                  "that the first client's job runs as warm as later ones; 0: none")
      ->type_name("N")->transform(Unsigned(0, 65535))->default_str(count(c.warmup_resolution));

  group("Limits (a request over one is refused)");
  app_.add_option("--max-upload-bytes", c.max_upload_bytes, "Draco bytes per request")
      ->type_name("S")->transform(Unsigned(1, kNoMax, true))
      ->default_str(FormatSize(c.max_upload_bytes));
  app_.add_option("--max-resolution", c.max_resolution, "voxels along any axis; 1-65535")
      ->type_name("N")->transform(Unsigned(1, 65535))->default_str(count(c.max_resolution));
  app_.add_option("--max-voxels", c.max_voxels, "voxels per grid")
      ->type_name("N")->transform(Unsigned(1, kNoMax))->default_str(count(c.max_voxels));
  app_.add_option("--max-triangles", c.max_triangles, "triangles per mesh")
      ->type_name("N")->transform(Unsigned(1, kNoMax))->default_str(count(c.max_triangles));
  app_.add_option("--memory-budget-bytes", c.memory_budget_bytes,
                  "estimated memory of all admitted jobs")
      ->type_name("S")->transform(Unsigned(1, kNoMax, true))
      ->default_str(FormatSize(c.memory_budget_bytes));

  group("Logging");
  app_.add_option("--log-level", c.log_level,
                  "trace | debug | info | warn | error | critical | off")
      ->type_name("L")
      ->check(OneOf({"trace", "debug", "info", "warn", "error", "critical", "off"}))
      ->default_str(c.log_level);
  app_.add_option_function<std::string>(
          "--log-format",
          [config](const std::string& v) {
            config->log_format = v == "json" ? LogFormat::kJson : LogFormat::kText;
          },
          "text | json")
      ->type_name("F")->check(OneOf({"text", "json"}))
      ->default_str(c.log_format == LogFormat::kJson ? "json" : "text");
}

std::string Flags::Describe(const CLI::ParseError& e) const {
  const std::string what = e.what();
  if (dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr) {
    const std::vector<std::string> extras = app_.remaining();
    if (!extras.empty()) {
      const std::string& first = extras.front();
      if (first.size() > 1 && first[0] == '-')
        return "unknown flag '" + first.substr(0, first.find('=')) + "'";
      return "unexpected argument '" + first + "'";
    }
  }
  if (dynamic_cast<const CLI::ArgumentMismatch*>(&e) != nullptr) {
    // CLI11 says "--workers: 1 required N missing".
    for (const CLI::Option* option : app_.get_options())
      if (StartsWith(what, option->get_name() + ": "))
        return option->get_name() + ": needs a value";
  }
  return what;
}

Status Flags::ParseCommandLine(const std::vector<std::string>& args) {
  try {
    app_.parse(std::vector<std::string>(args.rbegin(), args.rend()));  // CLI11 pops from the back
    return Status::Ok();
  } catch (const CLI::CallForHelp&) {
  } catch (const CLI::ParseError& e) {
    if (app_.get_help_ptr()->count() == 0) return InvalidArgument(Describe(e));
  }
  config_->help = true;
  return Status::Ok();
}

Status Flags::Feed(CLI::Option* option, const std::string& value, const std::string& source) {
  option->clear();
  option->add_result(value);
  try {
    option->run_callback();
  } catch (const CLI::ParseError& e) {
    option->clear();
    std::string message = e.what();
    if (StartsWith(message, option->get_name() + ": "))
      message.erase(0, option->get_name().size() + 2);
    return InvalidArgument(source + ": " + message);
  }
  option->clear();  // so that a flag for it later is its only value
  return Status::Ok();
}

Status Flags::ApplyFile(const std::string& path, const std::string& named_by) {
  std::ifstream in(path);
  if (!in) return InvalidArgument(named_by + ": cannot read config file '" + path + "'");
  std::vector<CLI::ConfigItem> items;
  try {
    items = CLI::ConfigTOML().from_config(in);
  } catch (const CLI::ParseError& e) {
    return InvalidArgument(path + ": " + e.what());
  }
  std::set<std::string> seen;
  for (const CLI::ConfigItem& item : items) {
    if (item.name == "++" || item.name == "--") continue;  // CLI11's [table] start and end marks
    std::string key = item.fullname();
    std::replace(key.begin(), key.end(), '_', '-');
    CLI::Option* option = app_.get_option_no_throw("--" + key);
    if (option == nullptr)
      return InvalidArgument(path + ": unknown key '" + item.fullname() +
                             "' (the keys are voxelizer-server's flags without --)");
    if (!option->get_configurable())
      return InvalidArgument(path + ": " + key +
                             ": only on the command line, not in a config file");
    if (!seen.insert(key).second) return InvalidArgument(path + ": " + key + ": set twice");
    if (item.inputs.size() != 1)
      return InvalidArgument(path + ": " + key + ": needs one value, got " +
                             std::to_string(item.inputs.size()));
    RETURN_IF_ERROR(Feed(option, item.inputs.front(), path + ": " + key));
  }
  return Status::Ok();
}

Status Flags::ApplyEnvironment(const EnvLookup& env) {
  for (CLI::Option* option : Settings()) {
    const std::string name = EnvName(option);
    if (const std::optional<std::string> value = env(name))
      RETURN_IF_ERROR(Feed(option, *value, name));
  }
  return Status::Ok();
}

std::string Flags::SettingsFile() {
  std::ostringstream out;
  out << "# voxelizer-server --config FILE\n";
  std::string group;
  for (const CLI::Option* option : Settings()) {
    if (option->get_group() != group) out << "\n# " << (group = option->get_group()) << "\n";
    const std::string& name = option->get_single_name();
    const std::string& value = option->get_default_str();
    if (value.empty()) {
      out << "# " << name << " (unset)\n";
      continue;
    }
    const bool number = value.find_first_not_of("0123456789") == std::string::npos;
    out << name << " = " << (number ? value : "\"" + value + "\"") << "\n";
  }
  return out.str();
}

}  // namespace

std::string ServerUsage() {
  ServerConfig defaults;
  return Flags(&defaults).Usage();
}

StatusOr<ServerConfig> ParseServerConfig(const std::vector<std::string>& args,
                                         const EnvLookup& env) {
  // The command line first, on its own: it rejects bad flags early and says whether to stop
  // for --help and which file to read.
  ServerConfig command_line;
  RETURN_IF_ERROR(Flags(&command_line).ParseCommandLine(args));
  if (command_line.help) return command_line;

  // Then the layers from the bottom up, each writing over the one before.
  ServerConfig config;
  Flags layers(&config);
  std::string file = command_line.config_file;
  std::string named_by = "--config";
  if (file.empty() && env) {
    file = env("VOXELIZER_CONFIG").value_or("");
    named_by = "VOXELIZER_CONFIG";
  }
  if (!file.empty()) RETURN_IF_ERROR(layers.ApplyFile(file, named_by));
  if (env) RETURN_IF_ERROR(layers.ApplyEnvironment(env));
  RETURN_IF_ERROR(layers.ParseCommandLine(args));
  config.config_file = file;
  return config;
}

std::string FormatServerConfig(const ServerConfig& config) {
  ServerConfig copy = config;
  return Flags(&copy).SettingsFile();
}

}  // namespace voxel::server
