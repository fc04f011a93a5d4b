// The listening port's transport security, from --tls-cert/--tls-key/--tls-client-ca: plaintext
// without them, TLS with a certificate and key, mutual TLS (every client must present a
// certificate signed by the client CA) with a client CA too. The files are checked at start and,
// with reload_seconds > 0, re-read by gRPC that often: a renewed certificate (cert-manager, a
// rotated Kubernetes Secret) is served to new connections without a restart.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/security/server_credentials.h>

#include "common/status.h"
#include "server/server_config.h"

namespace voxel::server {

// Errors: INVALID_ARGUMENT naming the flag: a certificate without its key or the other way
// round, a client CA without a server certificate, a file that cannot be read or holds no PEM
// block of the expected kind.
StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(const TlsFiles& files);

}  // namespace voxel::server
