#include "daemon_core/command_shaper.hpp"

#include <algorithm>

namespace skid {

CommandShaper::CommandShaper(const OcpParams& ocp, double control_rate_hz, double decel_rad_s2)
    : ocp_(ocp), period_s_(1.0 / control_rate_hz), decel_rad_s2_(decel_rad_s2) {}

// Both wheels by one factor: the faster one decel_rad_s2 * dt_s closer to 0, the slower one in
// proportion, so the ratio of the wheels, the curvature of the arc, is kept to rest (equal steps
// would stop the inner wheel first and pivot the platform off a curve; docs/safety.md, "Rate limit").
WheelSpeeds CommandShaper::ramp_down(double dt_s) const {
  const double fastest = last_.cwiseAbs().maxCoeff();
  const double factor = (fastest - decel_rad_s2_ * dt_s) / fastest;
  if (!(factor > 0.0)) return WheelSpeeds::Zero();  // within one step of rest, or at rest (0 / 0)
  return last_ * factor;
}

// The NLP bounds u*_1 against the measured u_0 over one stage, which alone allows du * stage_dt
// between two commands one period apart: the stream itself is bounded here.
WheelSpeeds CommandShaper::rate_limited(const WheelSpeeds& u, const WheelSpeeds& from,
                                        double dt_s, bool decelerating) const {
  const double T = std::clamp(dt_s, 0.0, decelerating ? 1.0 : 10.0 * period_s_);
  return ocp_.rate_limited(u, from, T);
}

WheelSpeeds CommandShaper::first_command(const WheelSpeeds& target, const WheelSpeeds& measured,
                                         const WheelSpeeds& u_lo) const {
  WheelSpeeds from = measured.allFinite() ? measured : WheelSpeeds::Zero();
  from = from.cwiseMax(u_lo).cwiseMin(ocp_.u_max);
  const WheelSpeeds to = target.allFinite() ? target : from;
  return rate_limited(to, from, period_s_, false).cwiseMax(u_lo).cwiseMin(ocp_.u_max);
}

WheelSpeeds CommandShaper::shape(State state, WheelSpeeds cmd, const WheelSpeeds& floor,
                                 bool limit, double dt_s) {
  const bool sends_run = wire_mode(state) == protocol::CommandMode::kRun;
  if (!sends_run) {
    cmd.setZero();
  } else if (last_sent_run_ && limit) {
    if (state == State::kRun) cmd = cmd.cwiseMax(floor).cwiseMin(ocp_.u_max);
    cmd = rate_limited(cmd, last_, dt_s, state == State::kDecel);
  }
  last_sent_run_ = sends_run;
  last_ = cmd;
  return cmd;
}

}  // namespace skid
