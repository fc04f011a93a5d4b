// Small files named by command-line flags (certificates, keys, token files), read whole. Errors
// are INVALID_ARGUMENT and name the flag and the path, so a start-up failure says what to fix.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace voxel {

StatusOr<std::string> ReadFlagFile(const std::string& flag, const std::string& path);

// ReadFlagFile, and the text must hold a PEM block of kind `block` ("CERTIFICATE",
// "PRIVATE KEY"): gRPC takes any bytes and fails only at the first handshake.
StatusOr<std::string> ReadFlagPem(const std::string& flag, const std::string& path,
                                  const std::string& block);

// `s` without leading and trailing whitespace (' ', \t, \r, \n, \f, \v).
std::string_view TrimWhitespace(std::string_view s);

// The tokens of an --auth-token-file's text: one per line, '#' comments and blank lines ignored
// (the server's file and the client's are the same format). Errors: INVALID_ARGUMENT when there
// are none, or when a line holds whitespace inside a token (a pasted "Bearer x", or two tokens
// on one line).
StatusOr<std::vector<std::string>> ParseTokenFile(std::string_view text);

}  // namespace voxel
