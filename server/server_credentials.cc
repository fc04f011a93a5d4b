#include "server/server_credentials.h"

#include <memory>

#include <grpcpp/security/server_credentials.h>
#include <grpcpp/security/tls_certificate_provider.h>
#include <grpcpp/security/tls_credentials_options.h>
#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include "common/flag_files.h"

namespace voxel::server {
namespace {

template <typename T, void (*Free)(T*)>
struct OpenSslDeleter {
  void operator()(T* p) const { Free(p); }
};
using BioPtr = std::unique_ptr<BIO, OpenSslDeleter<BIO, BIO_free_all>>;
using X509Ptr = std::unique_ptr<X509, OpenSslDeleter<X509, X509_free>>;
using KeyPtr = std::unique_ptr<EVP_PKEY, OpenSslDeleter<EVP_PKEY, EVP_PKEY_free>>;

BioPtr MemoryBio(const std::string& pem) { return BioPtr(BIO_new_mem_buf(pem.data(), int(pem.size()))); }

// Never prompts for a passphrase (OpenSSL's default asks on the terminal): an encrypted key
// simply fails to load.
int NoPassphrase(char*, int, int, void*) { return 0; }

// gRPC's reloading credentials accept a key that is not the certificate's and fail every
// handshake instead (logging "Invalid private key"); checked here, it is a start error.
Status CheckKeyPair(const TlsFiles& files, const std::string& cert_pem, const std::string& key_pem) {
  BioPtr cert_bio = MemoryBio(cert_pem), key_bio = MemoryBio(key_pem);
  X509Ptr cert(cert_bio ? PEM_read_bio_X509(cert_bio.get(), nullptr, NoPassphrase, nullptr) : nullptr);
  KeyPtr key(key_bio ? PEM_read_bio_PrivateKey(key_bio.get(), nullptr, NoPassphrase, nullptr) : nullptr);
  const bool match = cert && key && X509_check_private_key(cert.get(), key.get()) == 1;
  ERR_clear_error();  // OpenSSL's error queue is per thread; leave nothing for gRPC to find
  if (!cert) return InvalidArgument("--tls-cert " + files.cert + ": the certificate cannot be parsed");
  if (!key)
    return InvalidArgument("--tls-key " + files.key +
                           ": the key cannot be parsed (a passphrase-protected key is not supported)");
  if (!match)
    return InvalidArgument("--tls-key " + files.key + " is not the private key of --tls-cert " +
                           files.cert);
  return Status::Ok();
}

}  // namespace

StatusOr<std::shared_ptr<grpc::ServerCredentials>> MakeServerCredentials(const TlsFiles& files) {
  if (!files.enabled()) return grpc::InsecureServerCredentials();
  if (files.cert.empty() != files.key.empty())
    return InvalidArgument("--tls-cert and --tls-key go together: give both or neither");
  if (files.cert.empty())
    return InvalidArgument("--tls-client-ca needs --tls-cert and --tls-key (mutual TLS is TLS first)");

  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  ASSIGN_OR_RETURN(pair.cert_chain, ReadFlagPem("--tls-cert", files.cert, "CERTIFICATE"));
  ASSIGN_OR_RETURN(pair.private_key, ReadFlagPem("--tls-key", files.key, "PRIVATE KEY"));
  RETURN_IF_ERROR(CheckKeyPair(files, pair.cert_chain, pair.private_key));
  std::string client_ca;
  if (!files.client_ca.empty()) {
    ASSIGN_OR_RETURN(client_ca, ReadFlagPem("--tls-client-ca", files.client_ca, "CERTIFICATE"));
  }
  const grpc_ssl_client_certificate_request_type request =
      files.client_ca.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                              : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;

  if (files.reload_seconds > 0) {
    // gRPC reads the files now and every reload_seconds on its own thread; a read that fails
    // keeps what it had (and logs why). The checks above still make a wrong file a start error.
    auto provider = std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
        files.key, files.cert, files.client_ca, files.reload_seconds);
    grpc::experimental::TlsServerCredentialsOptions options(provider);
    options.watch_identity_key_cert_pairs();
    if (!files.client_ca.empty()) options.watch_root_certs();
    options.set_cert_request_type(request);
    return grpc::experimental::TlsServerCredentials(options);
  }
  grpc::SslServerCredentialsOptions options(request);
  options.pem_key_cert_pairs.push_back(std::move(pair));
  options.pem_root_certs = std::move(client_ca);
  return grpc::SslServerCredentials(options);
}

}  // namespace voxel::server
