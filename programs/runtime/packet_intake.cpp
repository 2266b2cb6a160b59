// The daemon's packet intake (packet_intake.hpp).
#include <algorithm>

#include "runtime/packet_intake.hpp"

namespace skid {

PacketIntake::PacketIntake(const DaemonParams& d, DaemonCore* core, const protocol::AuthKey& key)
    : core_(core), limits_(d.limits), key_(key), min_quality_(d.min_pose_quality) {
  protocol::SequenceFilter::Params sp;
  sp.restart_timeout_ns = static_cast<uint64_t>(std::max(0.0, d.sequence_restart_timeout_s) * 1e9);
  pose_seq_ = protocol::SequenceFilter(sp);
  wheel_seq_ = protocol::SequenceFilter(sp);
}

namespace {
// Age the sender reports (send time - capture/sample time), bounded to a sane range so that a
// wrong sender clock cannot move the sample into the future or far into the past.
double reported_age_s(uint64_t sender_ns, uint64_t sample_ns) {
  if (sample_ns >= sender_ns) return 0.0;
  return std::min(1.0, static_cast<double>(sender_ns - sample_ns) * 1e-9);
}
}  // namespace

void PacketIntake::pose_packet(const uint8_t* data, std::size_t size, int64_t rx_ns, double rx_s) {
  protocol::PoseMessage m;
  protocol::RejectReason r = protocol::decode(data, size, &m, limits_, auth_key());
  if (r == protocol::RejectReason::kNone) r = pose_seq_.check(m.sequence, static_cast<uint64_t>(rx_ns));
  pose_.add(r);
  if (r != protocol::RejectReason::kNone) return;
  if (m.quality < min_quality_) {
    ++low_quality_;
    return;
  }
  const double capture_s = rx_s - reported_age_s(m.sender_time_ns, m.capture_time_ns);
  core_->on_pose(rx_s, capture_s, Pose(m.x_m, m.y_m, m.alpha_rad), m.sequence);
}

void PacketIntake::wheel_packet(const uint8_t* data, std::size_t size, int64_t rx_ns, double rx_s) {
  protocol::WheelSpeedsMessage m;
  protocol::RejectReason r = protocol::decode(data, size, &m, limits_, auth_key());
  if (r == protocol::RejectReason::kNone) r = wheel_seq_.check(m.sequence, static_cast<uint64_t>(rx_ns));
  wheel_.add(r);
  if (r != protocol::RejectReason::kNone) return;
  const double sample_s = rx_s - reported_age_s(m.sender_time_ns, m.sample_time_ns);
  core_->on_wheels(sample_s, m.wheel_rad_s, m.sequence);
}

}  // namespace skid
