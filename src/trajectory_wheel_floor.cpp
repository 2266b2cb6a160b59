// The lower wheel-speed bound along a trajectory: skid/wheel_floor.hpp, docs/velocity.md.
#include "skid/wheel_floor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "skid/feasibility.hpp"

namespace skid {

WheelFloor::WheelFloor(const OcpParams& ocp) : lower_(ocp.u_lower()) {}

WheelFloor::WheelFloor(const Trajectory& trajectory, const Model& model, const OcpParams& ocp,
                       double step_s)
    : WheelFloor(ocp) {
  // Only a positive forward-only floor keeps the platform from following the reference to rest.
  if (ocp.direction != DriveDirection::kForwardOnly || !(lower_.maxCoeff() > 0.0)) return;
  const double du = std::min(ocp.du_max.minCoeff(), -ocp.du_min.maxCoeff());
  rise_s_ = lower_.maxCoeff() / (0.5 * du);
  const double T = trajectory.duration_s();
  if (!(step_s > 0.0) || !std::isfinite(T) || !(T > 0.0)) return;
  // At most a million samples (14 h at 0.05 s): an endless test reference is scanned coarsely.
  constexpr double kMaxSamples = 1e6;
  step_s = std::max(step_s, T / kMaxSamples);
  const long n = static_cast<long>(std::ceil(T / step_s));
  bool moved = false, resting = false;
  for (long i = 0; i <= n; ++i) {
    const double t = std::min(i * step_s, T);
    const ReferenceSample s = trajectory.sample(t);
    const WheelSpeeds u = model.wheel_speeds(s.speed_mps, s.yaw_rate_radps);
    const bool moving = u.allFinite() && reference_moving(u, ocp);
    if (moving) {
      if (resting) rests_.back().end_s = t;
      moved = true;
      resting = false;
    } else if (moved && !resting) {
      rests_.push_back({t, std::numeric_limits<double>::infinity()});
      resting = true;
    }
  }
}

WheelSpeeds WheelFloor::at(double t_s) const {
  double f = 1.0;  // fraction of u_lower
  for (const Rest& r : rests_) {
    if (t_s >= release_begin_s(r) && t_s <= r.end_s) return lower_.cwiseMin(0.0);
    if (t_s > r.end_s && t_s < release_end_s(r)) f = std::min(f, (t_s - r.end_s) / rise_s_);
  }
  if (!(f >= 0.0)) f = 1.0;  // t_s NaN: the full bound
  return f * lower_;
}

}  // namespace skid
