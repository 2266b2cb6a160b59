// The one place a command is clamped (docs/safety.md, "Rate limit"): RUN's box between the floor
// of its stage and u_max, the rate bound between two commands sent, DECEL's ramp to rest, and
// zero on the wire outside RUN. It keeps the last command sent, which each bound starts from.
#pragma once
#include "daemon_core/core_state.hpp"
#include "skid/ocp.hpp"
#include "skid/types.hpp"

namespace skid {

class CommandShaper {
 public:
  CommandShaper(const OcpParams& ocp, double control_rate_hz, double decel_rad_s2);

  // DECEL's command: the last one sent scaled towards 0, its faster wheel decel_rad_s2 * dt_s
  // closer to 0, the other in proportion (the arc is kept).
  WheelSpeeds ramp_down(double dt_s) const;
  // `u` at most du * T from `from`, T the time since the last command: in RUN at most 10
  // periods' worth (after a stall the stream resumes as a ramp, not a step), decelerating the
  // whole time (the ramp's own step is within du: a stall must not delay the STOP).
  WheelSpeeds rate_limited(const WheelSpeeds& u, const WheelSpeeds& from, double dt_s,
                           bool decelerating) const;
  // A start's first command: from the measured speeds projected into [u_lo, u_max] towards
  // `target` within one period's bound, never below u_lo.
  WheelSpeeds first_command(const WheelSpeeds& target, const WheelSpeeds& measured,
                            const WheelSpeeds& u_lo) const;
  // What the cycle sends in `state` for the state's command `cmd`: zero unless the wire mode is
  // RUN; after a RUN command (and when `limit`: not a start's first command, already shaped)
  // RUN's box [floor, u_max] first, then the rate bound over dt_s. From a last command inside
  // the box the result stays inside it; from one below the floor (a DECEL for late wheel speeds
  // ramped there) the stream climbs back at the rate bound instead of stepping up to it.
  WheelSpeeds shape(State state, WheelSpeeds cmd, const WheelSpeeds& floor, bool limit,
                    double dt_s);
  const WheelSpeeds& last() const { return last_; }

 private:
  OcpParams ocp_;
  double period_s_;
  double decel_rad_s2_;
  WheelSpeeds last_ = WheelSpeeds::Zero();
  bool last_sent_run_ = false;  // last_ was a RUN command: the next one is rate-limited
};

}  // namespace skid
