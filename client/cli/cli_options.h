// The `voxelize` command line: every flag, parsed once into CliOptions; the usage text.
// Nothing below main() sees argv.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "client/lib/channel_security.h"
#include "client/lib/job_settings.h"
#include "io/volume_formats.h"
#include "gpu/backend_factory.h"

namespace voxel::client {

struct CliOptions {
  std::vector<std::string> inputs;     // mesh files and folders (searched recursively)
  std::vector<std::string> outputs;    // -o: one input only; one file per format
  std::string out_dir;                 // --out-dir: outputs named after each input
  std::vector<io::VolumeFormat> formats;   // --format (with --out-dir; default binvox)
  JobSettings job;
  std::string server;                  // gRPC target; empty: run in this process
  std::vector<std::string> server_targets;  // --server's comma-separated targets
  uint32_t split = 1;                  // --split: x ranges per job, over the targets
  ChannelSecurity security;            // for --server and --health
  std::chrono::milliseconds deadline{0};  // per attempt; 0: none
  int retries = 6;                     // further attempts after UNAVAILABLE / RESOURCE_EXHAUSTED
  unsigned jobs = 1;                   // files in flight
  bool skip_existing = false;
  bool quiet = false;
  bool stats = false;                  // one JSON object per file on stdout
  int position_bits = 0;               // upload quantization: 0 exact, -1 automatic, N bits
  gpu::BackendOptions backend;         // --local only
  std::string health_target;           // --health: only check that server's health
  bool help = false;
};

// The options, or a usage error's message (naming the flag: "--jobs: needs an integer in
// 1..256"; an unknown flag is one). Flags act in argv's order: a repeated flag's last value wins,
// except -o, which adds up; -h / --help stops there and returns options with help set. Checks
// combinations too (one of -o / --out-dir, exactly one of -r / --voxel-size, -o only with one
// input, ...). The parsing is CLI11's (cli_options.cc defines the flags).
struct ParsedCli {
  std::optional<CliOptions> options;
  std::string error;
};
ParsedCli ParseCli(int argc, const char* const* argv);

// The --help text, made from the same flag definitions (grouped; every flag listed).
extern const char* const kCliUsage;

}  // namespace voxel::client
