// Small files named by command-line flags (certificates, keys, token files), read whole. Errors
// are INVALID_ARGUMENT and name the flag and the path, so a start-up failure says what to fix.
#pragma once

#include <string>

#include "common/status.h"

namespace voxel {

StatusOr<std::string> ReadFlagFile(const std::string& flag, const std::string& path);

// ReadFlagFile, and the text must hold a PEM block of kind `block` ("CERTIFICATE",
// "PRIVATE KEY"): gRPC takes any bytes and fails only at the first handshake.
StatusOr<std::string> ReadFlagPem(const std::string& flag, const std::string& path,
                                  const std::string& block);

}  // namespace voxel
