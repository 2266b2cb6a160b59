// Glue shared by skid-nmpcd, skid-sim and skid-replay: the default config path and the address
// checks; the daemon's packet intake is packet_intake.hpp.
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "app_config/app_config.hpp"
#include "runtime/packet_intake.hpp"
#include "runtime/tool_cli.hpp"

namespace skid {

// Exit codes and load_config(): the tools' shared convention (programs/runtime/tool_cli.hpp).

// The config file read when no --config is given: /etc/skid-nmpc/<name>, or, for a binary run
// from the build folder, <source>/config/<name>. The build writes the source's config folder into
// kBuildTreeConfigFile next to the executables; nothing installs that file, so an installed
// binary carries no build path and reads only /etc/skid-nmpc (docs/daemon.md, "Configuration").
constexpr const char* kSystemConfigDir = "/etc/skid-nmpc";
constexpr const char* kBuildTreeConfigFile = "skid-build-config-dir";
std::string default_config_path(const std::string& name);

// Every address of the daemon section resolved as its sockets resolve them (UdpEndpoint); false
// and *error naming the key otherwise.
bool resolve_addresses(const DaemonParams& d, std::string* error);
// Binds (and closes again) the two input sockets as start-up does; false and *error naming the
// key and the reason (address in use, permission denied for a port below 1024).
bool check_binds(const DaemonParams& d, std::string* error);

}  // namespace skid
