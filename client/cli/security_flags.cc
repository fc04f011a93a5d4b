#include "client/cli/security_flags.h"

#include <string_view>

#include "client/cli/flag_rules.h"

namespace voxel::client {

void AddSecurityFlags(CLI::App& app, ChannelSecurity* security, const std::string& group) {
  app.add_flag_callback("--tls", [security] { security->tls = true; },
                        "use TLS, verifying the server against the system's CAs")
      ->group(group);
  struct ValueFlag {
    const char* name;
    std::string ChannelSecurity::*field;
    const char* value;  // as --help names it
    const char* need;
    const char* description;
  };
  static constexpr const char* kPath = "needs a file path";
  const ValueFlag flags[] = {
      {"--tls-ca", &ChannelSecurity::ca_file, "FILE", kPath,
       "use TLS, verifying the server against the PEM CAs in FILE"},
      {"--tls-cert", &ChannelSecurity::cert_file, "FILE", kPath,
       "mutual TLS: present this PEM client certificate (with --tls-key)"},
      {"--tls-key", &ChannelSecurity::key_file, "FILE", kPath, "the PEM private key of --tls-cert"},
      {"--tls-server-name", &ChannelSecurity::server_name, "N", "needs a host name",
       "verify the server's certificate for name N (default: the target's\nhost)"},
      {"--auth-token-file", &ChannelSecurity::token_file, "F", kPath,
       "send the first token in F as \"authorization: Bearer <token>\""},
  };
  for (const ValueFlag& flag : flags) {
    const bool implies_tls = std::string_view(flag.name).starts_with("--tls-");
    AddText(
        app, flag.name,
        [security, field = flag.field, implies_tls](const std::string& value) {
          security->*field = value;
          if (implies_tls) security->tls = true;
        },
        flag.need, flag.description)
        ->option_text(flag.value)
        ->group(group);
  }
}

}  // namespace voxel::client
