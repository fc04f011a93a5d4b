#include "server/server_credentials.h"

#include <fstream>
#include <sstream>

#include <grpcpp/security/server_credentials.h>

namespace voxel::server {
namespace {

// gRPC accepts any bytes here and fails only at the first handshake (or BuildAndStart, with a
// log line); checking for the PEM block up front turns a wrong file into a clear start error.
StatusOr<std::string> ReadPem(const char* flag, const std::string& path, const char* block) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return InvalidArgument(std::string(flag) + " " + path + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  const std::string pem = text.str();
  if (pem.find("-----BEGIN ") == std::string::npos || pem.find(block) == std::string::npos)
    return InvalidArgument(std::string(flag) + " " + path + ": no PEM " + block + " in the file");
  return pem;
}

}  // namespace

StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(const TlsFiles& files) {
  if (!files.enabled()) return grpc::InsecureServerCredentials();
  if (files.cert.empty() != files.key.empty())
    return InvalidArgument("--tls-cert and --tls-key go together: give both or neither");
  if (files.cert.empty())
    return InvalidArgument("--tls-client-ca needs --tls-cert and --tls-key (mutual TLS is TLS first)");

  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  ASSIGN_OR_RETURN(pair.cert_chain, ReadPem("--tls-cert", files.cert, "CERTIFICATE"));
  ASSIGN_OR_RETURN(pair.private_key, ReadPem("--tls-key", files.key, "PRIVATE KEY"));
  grpc::SslServerCredentialsOptions options(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  options.pem_key_cert_pairs.push_back(std::move(pair));
  if (!files.client_ca.empty()) {
    ASSIGN_OR_RETURN(options.pem_root_certs, ReadPem("--tls-client-ca", files.client_ca, "CERTIFICATE"));
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

}  // namespace voxel::server
