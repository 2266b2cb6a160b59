// Encoded POSE / WHEEL_SPEEDS datagrams for the daemon's intake, with the sender-reported age
// (send time - capture / sample time) as a parameter, plus a copy with a broken CRC.
#pragma once
#include <cstdint>
#include <cstring>

#include "skid/model.hpp"
#include "skid/protocol.hpp"

namespace skid::test {

struct Feed {
  uint8_t pose[protocol::kMaxMessageSize], wheel[protocol::kMaxMessageSize],
      junk[protocol::kMaxMessageSize];
  std::size_t pose_n = 0, wheel_n = 0;
  // Both messages sent at send_ns (sender clock); the pose captured and the wheels sampled
  // age_ns earlier (negative: a capture time after the send time, a wrong sender clock).
  // Wheels FL, FR, RR, RL from the side speeds u = (right, left).
  void make(uint32_t seq, uint64_t send_ns, const Pose& x, const WheelSpeeds& u, int64_t age_ns = 0,
            double quality = 1.0) {
    protocol::PoseMessage pm;
    pm.sequence = seq;
    pm.sender_time_ns = send_ns;
    pm.capture_time_ns = static_cast<uint64_t>(static_cast<int64_t>(send_ns) - age_ns);
    pm.x_m = x(0);
    pm.y_m = x(1);
    pm.alpha_rad = x(2);
    pm.quality = quality;
    pose_n = protocol::encode(pm, pose, sizeof pose);
    protocol::WheelSpeedsMessage wm;
    wm.sequence = seq;
    wm.sender_time_ns = send_ns;
    wm.sample_time_ns = static_cast<uint64_t>(static_cast<int64_t>(send_ns) - age_ns);
    wm.wheel_rad_s = {u(1), u(0), u(0), u(1)};
    wheel_n = protocol::encode(wm, wheel, sizeof wheel);
    std::memcpy(junk, wheel, wheel_n);
    junk[25] ^= 0x5A;  // bad CRC
  }
};

}  // namespace skid::test
