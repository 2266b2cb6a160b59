#include "daemon_core/command_shaper.hpp"

#include <algorithm>

namespace skid {

CommandShaper::CommandShaper(const OcpParams& ocp, double control_rate_hz, double decel_rad_s2)
    : ocp_(ocp), period_s_(1.0 / control_rate_hz), decel_rad_s2_(decel_rad_s2) {}

WheelSpeeds CommandShaper::ramp_down(double dt_s) const {
  WheelSpeeds u = last_;
  const double step = decel_rad_s2_ * dt_s;
  for (int i = 0; i < 2; ++i) {
    if (u(i) > 0.0) u(i) = std::max(0.0, u(i) - step);
    else u(i) = std::min(0.0, u(i) + step);
  }
  return u;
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
