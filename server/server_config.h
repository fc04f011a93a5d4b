// Everything the server can be told, in one struct with in-class defaults. main() fills it from
// flags, the environment and an optional config file (ParseServerConfig); the rest of the server
// takes it as a value and reads none of them.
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
  uint64_t max_voxels = uint64_t(1) << 36;          // voxels per grid (4096^3)
  uint64_t max_triangles = 50'000'000;              // triangles per mesh
  // Estimated bytes of all admitted jobs together (grid volumes, mesh); see job_queue.h.
  uint64_t memory_budget_bytes = uint64_t(8) << 30;

  // On SIGTERM/SIGINT: how long in-flight calls may take before they are cancelled.
  std::chrono::milliseconds drain_timeout{30'000};
  // Before serving (and after a lost context is rebuilt) each worker voxelizes a built-in
  // sphere at up to this resolution, fitted to what it keeps between jobs (worker_warmup.h);
  // 0: none.
  uint32_t warmup_resolution = 1024;
  // A reply's encoded runs a worker may queue ahead of its client, and how long a worker waits
  // on a client that reads nothing while that buffer is full (server/slab_stream.h).
  uint64_t reply_buffer_bytes = uint64_t(64) << 20;
  std::chrono::milliseconds reply_stall_timeout{30'000};
  // A call whose client sends nothing this long during its upload is cancelled
  // (server/upload_watchdog.h).
  std::chrono::milliseconds upload_idle_timeout{30'000};
  // The longest a Voxelize call may take, upload to summary, whatever deadline its client set:
  // bounds jobs that run far longer than expected (e.g. unbatched ones with many parts).
  std::chrono::milliseconds max_call_time{3'600'000};
  // Threads that decode uploads off gRPC's threads, and how many finished uploads may wait
  // for one (server/decode_executor.h).
  size_t decode_threads = 2;
  size_t decode_queue = 64;

  std::string log_level = "info";  // trace debug info warn error critical off
  LogFormat log_format = LogFormat::kText;
  std::string port_file;  // when set, the bound port is written there once serving
  std::string metrics_listen;  // host:port for Prometheus text on /metrics; empty: none
  TlsFiles tls;
  // Bearer tokens every Voxelizer call must present (bearer_tokens.h); empty: no check.
  std::string auth_token_file;

  // What main() does rather than serve, and where the settings came from.
  bool help = false;          // --help: print usage, exit 0
  bool print_config = false;  // --print-config: print FormatServerConfig(*this), exit 0
  std::string config_file;    // the config file read (--config or VOXELIZER_CONFIG); empty: none
};

// The usage text for --help and usage errors: every flag with its meaning and default.
std::string ServerUsage();

// Looks up an environment variable; nullopt when unset. Injected so that tests need not touch
// the process environment.
using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;

// Four layers, each overriding the one before:
//   1. the defaults above;
//   2. a config file, named by --config FILE or else by VOXELIZER_CONFIG: TOML-style
//      `key = value` lines whose keys are the flags without "--" (`queue-capacity = 32`,
//      `max-upload-bytes = "64M"`; an underscore reads as a dash), `#` comments;
//   3. the environment, VOXELIZER_<FLAG> (VOXELIZER_WORKERS for --workers), looked up in `env`
//      (null: none), an empty value included;
//   4. flags, `--flag value` or `--flag=value`; the last of a repeated flag wins.
// One rule per setting in every layer: numbers are decimal digits, sizes take an optional K, M
// or G suffix (binary), and every value of every layer is checked, also one a later layer
// overrides. INVALID_ARGUMENT naming the flag, the variable, or the file and key, on a bad
// value, an unknown flag or key, a stray argument, a missing value or an unreadable file.
// --help anywhere on the command line wins over any error: a config with help set.
StatusOr<ServerConfig> ParseServerConfig(const std::vector<std::string>& args,
                                         const EnvLookup& env);

// `config`'s settings as a config file that ParseServerConfig reads back to the same settings;
// unset (empty) ones appear as comments.
std::string FormatServerConfig(const ServerConfig& config);

}  // namespace voxel::server
