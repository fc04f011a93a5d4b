#include "server/server_config.h"

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <limits>
#include <string_view>

namespace voxel::server {
namespace {

constexpr char kUsage[] = R"(usage: voxelizer-server [flags]

Serves voxelizer.v1.Voxelizer over gRPC, with grpc.health.v1 health and server reflection.
Every flag can also be set as an environment variable VOXELIZER_<FLAG> (e.g.
VOXELIZER_QUEUE_CAPACITY=32); a flag on the command line wins over the environment.

  --listen ADDR              host:port to serve on (default 0.0.0.0:50051; port 0 picks one)
  --port-file PATH           write the bound port to PATH once serving
  --metrics-listen ADDR      serve Prometheus metrics on http://ADDR/metrics (default off)
  --tls-cert PATH            serve TLS with this PEM certificate chain (with --tls-key)
  --tls-key PATH             the PEM private key of --tls-cert
  --tls-client-ca PATH       mutual TLS: require client certificates signed by these CAs
  --tls-reload-seconds N     re-read the TLS files this often, for renewed certificates
                             without a restart; 0 reads them once (default 60)
  --auth-token-file PATH     require "authorization: Bearer <token>" on every Voxelizer call,
                             tokens one per line; re-read when the file changes (health and
                             reflection stay open)
  --workers N                worker threads, one GPU context each (default 2)
  --queue-capacity N         jobs admitted beyond the running ones (default 16)
  --backend B                auto (GL on a hardware EGL device, else CPU) | gl | cpu
                             (default auto; gl also takes a software device)
  --egl-device D             auto | hardware | software | an eglQueryDevicesEXT index
  --cpu-threads N            CPU backend threads per worker; 0 = all cores (default 0)
  --max-upload-bytes S       Draco bytes per request (default 256M)
  --max-resolution N         voxels along any axis (default 4096)
  --max-voxels N             voxels per grid (default 2147483648)
  --max-triangles N          triangles per mesh (default 50000000)
  --memory-budget-bytes S    estimated memory of all admitted jobs (default 8G)
  --drain-timeout-ms MS      on SIGTERM/SIGINT, time in-flight calls get (default 30000)
  --log-level L              trace | debug | info | warn | error | critical | off
  --log-format F             text | json (default text)
  -h, --help                 show this help
Sizes (S) take an optional K, M or G suffix (powers of 1024).
)";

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

// One settable option: its flag name (without "--") and how a text value is applied.
struct Option {
  const char* name;
  std::function<Status(const std::string& value, ServerConfig* config)> apply;
};

std::function<Status(const std::string&, ServerConfig*)> Count(uint64_t ServerConfig::*field,
                                                               uint64_t min, bool sizes) {
  return [=](const std::string& v, ServerConfig* c) {
    std::optional<uint64_t> n = ParseUint64(v, sizes);
    if (!n || *n < min)
      return InvalidArgument("needs an integer >= " + std::to_string(min) +
                             (sizes ? " (K/M/G suffix allowed)" : "") + ", got '" + v + "'");
    c->*field = *n;
    return Status::Ok();
  };
}

template <typename T>
std::function<Status(const std::string&, ServerConfig*)> Small(T ServerConfig::*field,
                                                               uint64_t min, uint64_t max) {
  return [=](const std::string& v, ServerConfig* c) {
    std::optional<uint64_t> n = ParseUint64(v, false);
    if (!n || *n < min || *n > max)
      return InvalidArgument("needs an integer in [" + std::to_string(min) + ", " +
                             std::to_string(max) + "], got '" + v + "'");
    c->*field = T(*n);
    return Status::Ok();
  };
}

std::function<Status(const std::string&, ServerConfig*)> Path(std::string& (*field)(ServerConfig&)) {
  return [=](const std::string& v, ServerConfig* c) {
    if (v.empty()) return InvalidArgument("needs a file path");
    field(*c) = v;
    return Status::Ok();
  };
}

const std::vector<Option>& Options() {
  static const std::vector<Option> options = {
      {"listen",
       [](const std::string& v, ServerConfig* c) {
         if (v.empty() || v.find(':') == std::string::npos)
           return InvalidArgument("needs host:port, got '" + v + "'");
         c->listen = v;
         return Status::Ok();
       }},
      {"port-file",
       [](const std::string& v, ServerConfig* c) {
         c->port_file = v;
         return Status::Ok();
       }},
      {"metrics-listen",
       [](const std::string& v, ServerConfig* c) {
         if (v.find(':') == std::string::npos) return InvalidArgument("needs host:port, got '" + v + "'");
         c->metrics_listen = v;
         return Status::Ok();
       }},
      {"tls-cert", Path([](ServerConfig& c) -> std::string& { return c.tls.cert; })},
      {"tls-key", Path([](ServerConfig& c) -> std::string& { return c.tls.key; })},
      {"tls-client-ca", Path([](ServerConfig& c) -> std::string& { return c.tls.client_ca; })},
      {"tls-reload-seconds",
       [](const std::string& v, ServerConfig* c) {
         std::optional<uint64_t> n = ParseUint64(v, false);
         if (!n || *n > 86400) return InvalidArgument("needs seconds in [0, 86400], got '" + v + "'");
         c->tls.reload_seconds = uint32_t(*n);
         return Status::Ok();
       }},
      {"auth-token-file", Path([](ServerConfig& c) -> std::string& { return c.auth_token_file; })},
      {"workers", Small(&ServerConfig::workers, 1, 256)},
      {"queue-capacity", Small(&ServerConfig::queue_capacity, 0, 1'000'000)},
      {"backend",
       [](const std::string& v, ServerConfig* c) {
         StatusOr<gpu::BackendKind> kind = gpu::ParseBackendKind(v);
         if (!kind.ok()) return InvalidArgument("must be auto, gl or cpu, got '" + v + "'");
         c->backend.kind = kind.value();
         return Status::Ok();
       }},
      {"egl-device",
       [](const std::string& v, ServerConfig* c) {
         if (v.empty()) return InvalidArgument("must be auto, hardware, software or an index");
         c->backend.egl_device = v;
         return Status::Ok();
       }},
      {"cpu-threads",
       [](const std::string& v, ServerConfig* c) {
         std::optional<uint64_t> n = ParseUint64(v, false);
         if (!n || *n > 1024) return InvalidArgument("needs an integer in [0, 1024]");
         c->backend.cpu_threads = unsigned(*n);
         return Status::Ok();
       }},
      {"max-upload-bytes", Count(&ServerConfig::max_upload_bytes, 1, true)},
      {"max-resolution", Small(&ServerConfig::max_resolution, 1, 65535)},
      {"max-voxels", Count(&ServerConfig::max_voxels, 1, false)},
      {"max-triangles", Count(&ServerConfig::max_triangles, 1, false)},
      {"memory-budget-bytes", Count(&ServerConfig::memory_budget_bytes, 1, true)},
      {"drain-timeout-ms",
       [](const std::string& v, ServerConfig* c) {
         std::optional<uint64_t> n = ParseUint64(v, false);
         if (!n || *n > 24ull * 3600 * 1000) return InvalidArgument("needs milliseconds, got '" + v + "'");
         c->drain_timeout = std::chrono::milliseconds(*n);
         return Status::Ok();
       }},
      {"log-level",
       [](const std::string& v, ServerConfig* c) {
         for (const char* level : {"trace", "debug", "info", "warn", "error", "critical", "off"})
           if (v == level) {
             c->log_level = v;
             return Status::Ok();
           }
         return InvalidArgument("must be trace, debug, info, warn, error, critical or off");
       }},
      {"log-format",
       [](const std::string& v, ServerConfig* c) {
         if (v == "text") c->log_format = LogFormat::kText;
         else if (v == "json") c->log_format = LogFormat::kJson;
         else return InvalidArgument("must be text or json, got '" + v + "'");
         return Status::Ok();
       }},
  };
  return options;
}

std::string EnvName(const char* flag) {
  std::string name = "VOXELIZER_";
  for (const char* p = flag; *p; ++p)
    name += *p == '-' ? '_' : char(std::toupper(static_cast<unsigned char>(*p)));
  return name;
}

}  // namespace

const char* ServerUsage() { return kUsage; }

StatusOr<ServerConfig> ParseServerConfig(const std::vector<std::string>& args,
                                         const EnvLookup& env) {
  ServerConfig config;
  if (env) {
    for (const Option& option : Options()) {
      const std::string name = EnvName(option.name);
      if (std::optional<std::string> value = env(name)) {
        Status status = option.apply(*value, &config);
        if (!status.ok()) return InvalidArgument(name + ": " + status.message());
      }
    }
  }
  for (size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i];
    if (flag == "-h" || flag == "--help") {
      config.help = true;
      return config;
    }
    if (flag.rfind("--", 0) != 0) return InvalidArgument("unexpected argument '" + flag + "'");
    std::optional<std::string> value;
    if (const size_t eq = flag.find('='); eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag.resize(eq);
    }
    const Option* option = nullptr;
    for (const Option& o : Options())
      if (flag.compare(2, std::string::npos, o.name) == 0) option = &o;
    if (option == nullptr) return InvalidArgument("unknown flag '" + flag + "'");
    if (!value) {
      if (i + 1 >= args.size()) return InvalidArgument(flag + ": needs a value");
      value = args[++i];
    }
    Status status = option->apply(*value, &config);
    if (!status.ok()) return InvalidArgument(flag + ": " + status.message());
  }
  return config;
}

}  // namespace voxel::server
