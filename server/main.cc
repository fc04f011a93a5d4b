// voxelizer-server: flags, environment and config file -> ServerConfig (here only), logging, the
// server, then wait for SIGTERM/SIGINT and drain. Exit 0 after a drain (or --help,
// --print-config), 1 when the server cannot start, 2 on a usage error (a bad flag, variable or
// config file).
#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "server/logging.h"
#include "server/server.h"
#include "server/server_config.h"

namespace {

constexpr int kExitError = 1;
constexpr int kExitUsage = 2;

// Written to a temporary name first: a reader polling for the file never sees it half written.
voxel::Status WritePortFile(const std::string& path, int port) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << port << "\n";
    if (!out.good()) return voxel::Unavailable("cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return voxel::Unavailable("cannot rename " + tmp + " to " + path);
  return voxel::Status::Ok();
}

// gRPC's accept loop does not recover once accept4 fails with EMFILE (grpc/grpc#20418): the
// listener stays dead after the sockets close. Every connection is a descriptor, so the soft
// limit (often 1024) is raised to the hard one before anything listens.
void RaiseOpenFileLimit() {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
  const rlim_t before = limit.rlim_cur;
  if (limit.rlim_cur < limit.rlim_max) {
    limit.rlim_cur = limit.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &limit) != 0) limit.rlim_cur = before;
  }
  spdlog::info("open file limit {} (soft limit was {})", static_cast<unsigned long long>(limit.rlim_cur),
               static_cast<unsigned long long>(before));
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  voxel::StatusOr<voxel::server::ServerConfig> parsed = voxel::server::ParseServerConfig(
      args, [](const std::string& name) -> std::optional<std::string> {
        const char* value = std::getenv(name.c_str());
        if (value == nullptr) return std::nullopt;
        return std::string(value);
      });
  if (!parsed.ok()) {
    std::fprintf(stderr, "voxelizer-server: %s\n\n%s", parsed.status().message().c_str(),
                 voxel::server::ServerUsage().c_str());
    return kExitUsage;
  }
  const voxel::server::ServerConfig config = parsed.value();
  if (config.help) {
    std::fputs(voxel::server::ServerUsage().c_str(), stdout);
    return 0;
  }
  if (config.print_config) {
    std::fputs(voxel::server::FormatServerConfig(config).c_str(), stdout);
    return 0;
  }
  if (voxel::Status s = voxel::server::ConfigureLogging(config.log_level, config.log_format);
      !s.ok()) {
    std::fprintf(stderr, "voxelizer-server: %s\n", s.message().c_str());
    return kExitUsage;
  }
  if (!config.config_file.empty()) spdlog::info("settings from config file {}", config.config_file);

  // Blocked before any thread exists, so every thread inherits the mask and the signals are
  // only ever taken by the sigwait below, never delivered into a gRPC or GL thread.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  RaiseOpenFileLimit();
  voxel::StatusOr<std::unique_ptr<voxel::server::Server>> server =
      voxel::server::Server::Start(config);
  if (!server.ok()) {
    spdlog::critical("cannot start: {}", server.status().ToString());
    return kExitError;
  }
  if (!config.port_file.empty()) {
    if (voxel::Status s = WritePortFile(config.port_file, server.value()->port()); !s.ok()) {
      spdlog::critical("{}", s.ToString());
      return kExitError;
    }
  }

  int signal_number = 0;
  sigwait(&signals, &signal_number);
  spdlog::info("received {}: draining for up to {} ms", signal_number == SIGTERM ? "SIGTERM" : "SIGINT",
               config.drain_timeout.count());
  server.value()->Shutdown(std::chrono::steady_clock::now() + config.drain_timeout);
  server.value().reset();
  return 0;
}
