// Sets up the process's spdlog default logger: stderr, the given level, text or JSON lines.
// Job lines carry "job=<id>" at their start (see voxelize_call.cc); in JSON the whole message is
// one escaped "msg" field, so a log shipper can parse every line.
#pragma once

#include <string>

#include "common/status.h"
#include "server/server_config.h"

namespace voxel::server {

// INVALID_ARGUMENT for an unknown level.
Status ConfigureLogging(const std::string& level, LogFormat format);

}  // namespace voxel::server
