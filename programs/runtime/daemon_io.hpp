// Glue shared by skid-nmpcd, skid-sim and skid-replay: the default config path, address checks
// and the daemon's packet intake (decode, sequence filter, newest sample into the core).
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "core.hpp"
#include "app_config.hpp"
#include "tool_cli.hpp"
#include "skid/metrics.hpp"
#include "skid/protocol.hpp"

namespace skid {

// Exit codes and load_config(): the tools' shared convention (src/apps/tool_cli.hpp).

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

// Decodes, filters and hands packets of the two input streams to the core. The caller passes
// the receive time on the daemon clock and the monotonic ns for the sequence filter.
class PacketIntake {
 public:
  // key: daemon.auth (off when its size is 0): only signed datagrams with the right tag pass.
  PacketIntake(const DaemonParams& d, DaemonCore* core,
               const protocol::AuthKey& key = protocol::AuthKey());
  void pose_packet(const uint8_t* data, std::size_t size, int64_t rx_ns, double rx_s);
  void wheel_packet(const uint8_t* data, std::size_t size, int64_t rx_ns, double rx_s);
  // Streams gone quiet longer than the restart timeout may come back from a restarted sender.
  const protocol::RejectCounters& pose_counts() const { return pose_; }
  const protocol::RejectCounters& wheel_counts() const { return wheel_; }
  protocol::RejectCounters& pose_counts() { return pose_; }
  protocol::RejectCounters& wheel_counts() { return wheel_; }
  long low_quality_poses() const { return low_quality_; }
  const protocol::SequenceFilter& pose_filter() const { return pose_seq_; }
  const protocol::SequenceFilter& wheel_filter() const { return wheel_seq_; }
  // The key to sign commands with and check datagrams against; nullptr when authentication is off.
  const protocol::AuthKey* auth_key() const { return key_.enabled() ? &key_ : nullptr; }
  uint64_t bad_auth() const {
    return pose_[protocol::RejectReason::kBadAuth] + wheel_[protocol::RejectReason::kBadAuth];
  }

 private:
  DaemonCore* core_;
  protocol::Limits limits_;
  protocol::AuthKey key_;
  double min_quality_;
  protocol::SequenceFilter pose_seq_, wheel_seq_;
  protocol::RejectCounters pose_, wheel_;
  long low_quality_ = 0;
};

}  // namespace skid
