// The daemon's packet intake (docs/protocol.md): decode, sequence filter, newest sample into the
// core. skid-nmpcd and skid-replay feed it; skid-sim links the runtime without it being used.
#pragma once
#include <cstddef>
#include <cstdint>

#include "app_config/app_config.hpp"
#include "daemon_core/core.hpp"
#include "skid/protocol.hpp"

namespace skid {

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
