// The `voxelize-load` command line: every flag, parsed once into LoadOptions; the usage text.
// Nothing below main() sees argv.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "client/lib/channel_security.h"
#include "client/load/load_generator.h"

namespace voxel::client {

struct LoadOptions {
  LoadPlan plan;                     // all but credentials, which main loads from `security`
  ChannelSecurity security;
  std::vector<std::string> inputs;   // mesh files and folders
  std::string format = "text";       // the report on stdout: text, json or csv
  double max_error_rate = 0.0;       // exit 1 above it
  bool help = false;
};

// The options, or a usage error's message (naming the flag: "--concurrency: needs an integer
// in 1..4096"; an unknown flag is one). Flags act in argv's order: a repeated flag's last value
// wins, except --target, which adds up; -h / --help stops there and returns options with help
// set. Checks combinations too: --target and a mesh are required, --total and --duration
// exclude each other, and without either plan.total is 100. The parsing is CLI11's.
struct ParsedLoadCli {
  std::optional<LoadOptions> options;
  std::string error;
};
ParsedLoadCli ParseLoadCli(int argc, const char* const* argv);

// The --help text, made from the same flag definitions (grouped; every flag listed).
extern const char* const kLoadUsage;

}  // namespace voxel::client
