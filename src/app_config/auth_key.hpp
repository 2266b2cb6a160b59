// The key of the optional datagram authentication (docs/protocol.md, "Authentication"), read
// from daemon.auth.key_file / simulator.auth.key_file at start-up (and by --check-config).
#pragma once
#include <string>

#include "skid/protocol.hpp"

namespace skid {

// Loads `path` into *key: raw bytes, AuthKey::kMinBytes .. kMaxBytes of them. The file must be
// a regular file (symbolic links are not followed), owned by the process's effective user or
// root, with no permission bits for group or others (a key others can read is no secret), and
// readable. An empty path leaves *key off (size 0) and succeeds. On failure *error names the
// key and the path ("daemon.auth.key_file: must be ..., got '/etc/skid.key' (mode 0644)") and
// *key is off; the applications exit 78 (configuration).
bool load_auth_key(const std::string& key_name, const std::string& path, protocol::AuthKey* key,
                   std::string* error);

}  // namespace skid
