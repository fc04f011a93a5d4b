// Everything the server can be told, in one struct with in-class defaults. main() fills it from
// flags and the environment (ParseServerConfig); the rest of the server takes it as a value and
// reads neither flags nor the environment.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "gpu/backend_factory.h"

namespace voxel::server {

enum class LogFormat { kText, kJson };

// Paths of PEM files; all empty: plaintext (see server_credentials.h).
struct TlsFiles {
  std::string cert;       // certificate chain, the server's own first
  std::string key;        // private key of that certificate
  std::string client_ca;  // CA certificates that clients' certificates must chain to (mTLS)
  // How often the three files are re-read, so that renewed certificates are served without a
  // restart; 0: read once, at start.
  uint32_t reload_seconds = 60;
  bool enabled() const { return !cert.empty() || !key.empty() || !client_ca.empty(); }
};

struct ServerConfig {
  std::string listen = "0.0.0.0:50051";  // host:port; port 0 picks a free one (see port_file)
  size_t workers = 2;                    // worker threads, one GPU context each
  size_t queue_capacity = 16;            // jobs admitted beyond those running
  gpu::BackendOptions backend;           // auto | gl | cpu, EGL device, CPU threads

  // Limits: over one, a request is refused (see the proto for which code).
  uint64_t max_upload_bytes = uint64_t(256) << 20;  // Draco bytes per request
  uint32_t max_resolution = 4096;                   // voxels along any axis
  uint64_t max_voxels = uint64_t(1) << 31;          // voxels per grid
  uint64_t max_triangles = 50'000'000;              // triangles per mesh
  // Estimated bytes of all admitted jobs together (grid volumes, mesh); see job_queue.h.
  uint64_t memory_budget_bytes = uint64_t(8) << 30;

  // On SIGTERM/SIGINT: how long in-flight calls may take before they are cancelled.
  std::chrono::milliseconds drain_timeout{30'000};

  std::string log_level = "info";  // trace debug info warn error critical off
  LogFormat log_format = LogFormat::kText;
  std::string port_file;  // when set, the bound port is written there once serving
  std::string metrics_listen;  // host:port for Prometheus text on /metrics; empty: none
  TlsFiles tls;
  // Bearer tokens every Voxelizer call must present (bearer_tokens.h); empty: no check.
  std::string auth_token_file;
  bool help = false;      // --help: print usage, exit 0
};

// The usage text for --help and usage errors.
const char* ServerUsage();

// Looks up an environment variable; nullopt when unset. Injected so that tests need not touch
// the process environment.
using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;

// Defaults, overridden by environment variables (VOXELIZER_<FLAG>, e.g. VOXELIZER_WORKERS for
// --workers), overridden by flags (`--flag value` or `--flag=value`). Sizes take an optional
// K, M or G suffix (binary). INVALID_ARGUMENT naming the flag or variable on a bad value, an
// unknown flag or a missing value.
StatusOr<ServerConfig> ParseServerConfig(const std::vector<std::string>& args,
                                         const EnvLookup& env);

}  // namespace voxel::server
