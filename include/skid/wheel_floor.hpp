// The lower wheel-speed bound along a trajectory (docs/velocity.md, "The stop at rest").
// Forward only the wheels stay at or above u_min > 0, away from the hydraulic drive's dead zone
// (the paper). Where the reference comes to rest after it has moved (a pause, the end) that
// bound keeps the platform running on at u_min past the point where the reference stops. There
// the bound is released: 0 from kLeadS before the reference is at rest until it moves on, then
// back up to u_min at half the acceleration bound (slower than a creep start from rest,
// docs/rescale.md, so the floor never pushes the platform ahead of the reference). Stopping
// crosses the dead zone the way a DECEL does. The start from rest keeps u_min (the first
// command steps there, docs/safety.md); bidirectional the floor is -u_max everywhere.
#pragma once
#include <vector>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/trajectory.hpp"

namespace skid {

class WheelFloor {
 public:
  // The release begins this long before the reference is at rest: the stop from u_min at the
  // paper's 0.2 rad/s^2 takes 0.5 s, the retimed end (docs/rescale.md) about 0.8 s.
  static constexpr double kLeadS = 1.0;

  // The reference at rest (reference_moving false, skid/feasibility.hpp) over [begin_s, end_s]
  // after it has moved; end_s is +inf when it stays at rest (the end).
  struct Rest {
    double begin_s = 0.0, end_s = 0.0;
  };

  // u_lower() everywhere (no trajectory).
  explicit WheelFloor(const OcpParams& ocp);
  // Finds the rests on samples every step_s (start-up only: allocates).
  WheelFloor(const Trajectory& trajectory, const Model& model, const OcpParams& ocp,
             double step_s = 0.05);

  // The bound at trajectory time t_s, in [min(0, u_lower), u_lower]. No allocation.
  WheelSpeeds at(double t_s) const;
  const std::vector<Rest>& rests() const { return rests_; }
  // The stretches where the floor is below u_lower: [begin - kLeadS, end + rise].
  double release_begin_s(const Rest& r) const { return r.begin_s - kLeadS; }
  double release_end_s(const Rest& r) const { return r.end_s + rise_s_; }

 private:
  WheelSpeeds lower_;
  double rise_s_ = 0.0;  // 0 to u_lower at half the acceleration bound
  std::vector<Rest> rests_;
};

}  // namespace skid
