// How the command-line tools reach a server: plaintext, TLS or mutual TLS, and the bearer token
// they present; what their flags say (client/cli/security_flags.h defines those flags) and the
// credentials they load.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <grpcpp/channel.h>
#include <grpcpp/security/credentials.h>

#include "common/status.h"

namespace voxel::client {

// The flags as given; nothing is read until LoadCredentials.
struct ChannelSecurity {
  bool tls = false;          // --tls; implied by every other --tls-* flag
  std::string ca_file;       // --tls-ca: PEM roots for the server's certificate (default: system's)
  std::string cert_file;     // --tls-cert: PEM client certificate, for mutual TLS
  std::string key_file;      // --tls-key: its PEM private key
  std::string server_name;   // --tls-server-name: the name to verify instead of the target's host
  std::string token_file;    // --auth-token-file: its first token is sent on every call
};

// Combinations no single flag can check ("--tls-cert without --tls-key").
std::optional<std::string> CheckSecurity(const ChannelSecurity& security);

// What the files say, ready for channels.
struct ClientCredentials {
  std::shared_ptr<grpc::ChannelCredentials> channel;  // null: plaintext
  std::string server_name;                            // TLS name override; empty: the target's
  std::string bearer_token;                           // empty: none sent
};

// Errors: INVALID_ARGUMENT naming the flag and file (unreadable, no PEM block, no token).
StatusOr<ClientCredentials> LoadCredentials(const ChannelSecurity& security);

// A channel to `target` with them (see MakeVoxelizerChannel).
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& target,
                                           const ClientCredentials& credentials,
                                           bool own_connection = false);

}  // namespace voxel::client
