#include "client/lib/channel_security.h"

#include <map>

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

using Setter = std::string ChannelSecurity::*;
const std::map<std::string, Setter>& PathFlags() {
  static const auto* flags = new std::map<std::string, Setter>{
      {"--tls-ca", &ChannelSecurity::ca_file},
      {"--tls-cert", &ChannelSecurity::cert_file},
      {"--tls-key", &ChannelSecurity::key_file},
      {"--tls-server-name", &ChannelSecurity::server_name},
      {"--auth-token-file", &ChannelSecurity::token_file},
  };
  return *flags;
}

}  // namespace

bool IsSecuritySwitch(const std::string& flag) { return flag == "--tls"; }

const std::vector<std::string>& SecurityValueFlags() {
  static const auto* names = [] {
    auto* v = new std::vector<std::string>;
    for (const auto& [name, field] : PathFlags()) v->push_back(name);
    return v;
  }();
  return *names;
}

bool IsSecurityFlag(const std::string& flag) { return PathFlags().count(flag) > 0; }

std::optional<std::string> ApplySecurityFlag(const std::string& flag, const std::string& value,
                                             ChannelSecurity* security) {
  const auto found = PathFlags().find(flag);
  if (found == PathFlags().end()) return "not a security flag";
  if (value.empty()) return flag == "--tls-server-name" ? "needs a host name" : "needs a file path";
  security->*(found->second) = value;
  if (flag.rfind("--tls-", 0) == 0) security->tls = true;
  return std::nullopt;
}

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
