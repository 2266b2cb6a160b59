// The operator interface's credential files (operator.token_file, tls_key_file, tls_cert_file),
// read once at OperatorServer::start with the rules of daemon.auth's key
// (src/app_config/auth_key.hpp):
// a regular file, no symbolic link, bounded in size, and for a secret (token, TLS key) owned by
// this user or root with no permission bits for group or others.
#pragma once
#include <string>

namespace skid {

enum class FileSecrecy { kSecret, kPublic };

// *text the file's contents as they are; false and *error
// ("operator.token_file: must be ..., got '/etc/x' (mode 0644)") otherwise.
bool read_credential_file(const std::string& key_name, const std::string& path,
                          FileSecrecy secrecy, std::string* text, std::string* error);

}  // namespace skid
