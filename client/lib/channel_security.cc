#include "client/lib/channel_security.h"

#include <vector>

#include "client/lib/voxelizer_client.h"
#include "common/flag_files.h"

namespace voxel::client {
namespace {

// The token file is the server's format (ParseTokenFile); the first token is sent.
StatusOr<std::string> ReadToken(const std::string& path) {
  ASSIGN_OR_RETURN(const std::string text, ReadFlagFile("--auth-token-file", path));
  StatusOr<std::vector<std::string>> tokens = ParseTokenFile(text);
  if (!tokens.ok()) return InvalidArgument("--auth-token-file " + path + ": " + tokens.status().message());
  return tokens->front();
}

}  // namespace

std::optional<std::string> CheckSecurity(const ChannelSecurity& s) {
  if (s.cert_file.empty() != s.key_file.empty())
    return "--tls-cert and --tls-key go together: give both or neither";
  return std::nullopt;
}

StatusOr<ClientCredentials> LoadCredentials(const ChannelSecurity& security) {
  ClientCredentials credentials;
  if (!security.token_file.empty()) {
    ASSIGN_OR_RETURN(credentials.bearer_token, ReadToken(security.token_file));
  }
  if (!security.tls) return credentials;
  grpc::SslCredentialsOptions ssl;
  if (!security.ca_file.empty()) {
    ASSIGN_OR_RETURN(ssl.pem_root_certs, ReadFlagPem("--tls-ca", security.ca_file, "CERTIFICATE"));
  }
  if (!security.cert_file.empty()) {
    ASSIGN_OR_RETURN(ssl.pem_cert_chain, ReadFlagPem("--tls-cert", security.cert_file, "CERTIFICATE"));
    ASSIGN_OR_RETURN(ssl.pem_private_key, ReadFlagPem("--tls-key", security.key_file, "PRIVATE KEY"));
  }
  credentials.channel = grpc::SslCredentials(ssl);
  credentials.server_name = security.server_name;
  return credentials;
}

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& target,
                                           const ClientCredentials& credentials,
                                           bool own_connection) {
  return MakeVoxelizerChannel(target, own_connection, credentials.channel, credentials.server_name);
}

}  // namespace voxel::client
