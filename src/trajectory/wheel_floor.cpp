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
  lead_s_ = lower_.maxCoeff() / du;
  rise_s_ = lower_.maxCoeff() / (0.5 * du);
  const double T = trajectory.duration_s();
  if (!(step_s > 0.0) || !std::isfinite(T) || !(T > 0.0)) return;
  // At most a million samples (14 h at 0.05 s): an endless test reference is scanned coarsely.
  constexpr double kMaxSamples = 1e6;
  step_s = std::max(step_s, T / kMaxSamples);
  const long n = static_cast<long>(std::ceil(T / step_s));
  const double inf = std::numeric_limits<double>::infinity();
  const double u_min = lower_.minCoeff();
  bool moved = false, resting = false, rising = false;
  double last_fast_s = -inf;  // the last sample at u_min or faster (mean wheel speed)
  double since_s = 0.0;       // the first motion or the end of the last rest
  for (long i = 0; i <= n; ++i) {
    const double t = std::min(i * step_s, T);
    const ReferenceSample s = trajectory.sample(t);
    const WheelSpeeds u = model.wheel_speeds(s.speed_mps, s.yaw_rate_radps);
    if (!u.allFinite()) continue;
    const bool fast = u.mean() >= u_min;
    if (reference_moving(u, ocp)) {
      if (!moved) since_s = t;
      if (resting) {
        rests_.back().end_s = t;
        since_s = t;
        rising = true;
      }
      moved = true;
      resting = false;
      if (fast && rising) {
        rests_.back().rise_begin_s = t;
        rising = false;
      }
    } else if (moved && !resting) {
      // Released from lead_s before the reference last fell below u_min (not before the first
      // motion or the last rest: a reference that creeps between two rests keeps it released).
      const double below_s = std::max(last_fast_s, since_s);
      // Never back at u_min since the last rest: released on from there to this one.
      if (rising) rests_.back().rise_begin_s = t;
      rests_.push_back({t, inf, below_s - lead_s_, inf});
      resting = true;
      rising = false;
    }
    if (fast) last_fast_s = t;
  }
}

WheelSpeeds WheelFloor::at(double t_s) const {
  double f = 1.0;  // fraction of u_lower; a NaN t_s matches no stretch: the full bound
  for (const Rest& r : rests_) {
    if (t_s >= r.release_begin_s && t_s <= r.rise_begin_s) return lower_.cwiseMin(0.0);
    if (t_s > r.rise_begin_s && t_s < r.rise_begin_s + rise_s_)
      f = std::min(f, (t_s - r.rise_begin_s) / rise_s_);
  }
  return f * lower_;
}

}  // namespace skid
