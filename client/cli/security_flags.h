// The flags that say how voxelize and voxelize-load reach a server (--tls, --tls-ca,
// --tls-cert, --tls-key, --tls-server-name, --auth-token-file), defined once for both.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "client/lib/channel_security.h"

namespace voxel::client {

// Adds the flags to `app` in `group`; parsing fills *security, which must outlive the parse.
// Every --tls-* flag implies --tls. A path or name flag given no value or "" ("--tls-ca=") is a
// usage error naming what it needs ("--tls-ca: needs a file path"). Combinations are
// CheckSecurity's, after the parse; nothing is read until LoadCredentials.
void AddSecurityFlags(CLI::App& app, ChannelSecurity* security, const std::string& group);

}  // namespace voxel::client
