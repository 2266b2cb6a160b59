// The lower wheel-speed bound along a trajectory (docs/velocity.md, "The stop at rest").
// Forward only the wheels stay at or above u_min > 0, away from the hydraulic drive's dead zone
// (the paper). Where the reference comes to rest after it has moved (a pause, the end) that
// bound keeps the platform running on at u_min while the reference stops. There the bound is
// released: 0 from lead_s() before the reference's mean wheel speed last falls below u_min on
// its way to rest, until it is back at u_min after the rest; then back up to u_min at half the
// acceleration bound (the reference is already at u_min then, so the floor never pushes the
// platform ahead of it). Stopping crosses the dead zone the way a DECEL does. The start from
// rest keeps u_min (the first command steps there, docs/safety.md); bidirectional the floor is
// -u_max everywhere.
#pragma once
#include <vector>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/trajectory.hpp"

namespace skid {

class WheelFloor {
 public:
  // The reference at rest (reference_moving false, skid/feasibility.hpp) over [begin_s, end_s]
  // after it has moved (end_s +inf: it stays at rest). The floor is 0 over
  // [release_begin_s, rise_begin_s] (rise_begin_s: the reference back at u_min after the rest;
  // +inf when it never is before the end or the next rest).
  struct Rest {
    double begin_s = 0.0, end_s = 0.0;
    double release_begin_s = 0.0, rise_begin_s = 0.0;
  };

  // u_lower() everywhere (no trajectory).
  explicit WheelFloor(const OcpParams& ocp);
  // Finds the rests on samples every step_s (start-up only: allocates). Non-finite samples of
  // the reference count neither as moving nor as at rest.
  WheelFloor(const Trajectory& trajectory, const Model& model, const OcpParams& ocp,
             double step_s = 0.05);

  // The bound at trajectory time t_s, in [min(0, u_lower), u_lower]. No allocation.
  WheelSpeeds at(double t_s) const;
  const std::vector<Rest>& rests() const { return rests_; }
  // Where the floor is below u_lower around a rest: [release_begin_s, rise_begin_s + rise_s()].
  double release_begin_s(const Rest& r) const { return r.release_begin_s; }
  double release_end_s(const Rest& r) const { return r.rise_begin_s + rise_s_; }
  // u_min over the acceleration bound: the stop from u_min at du (0.5 s with the paper's values).
  double lead_s() const { return lead_s_; }
  // 0 to u_lower at half the acceleration bound.
  double rise_s() const { return rise_s_; }

 private:
  WheelSpeeds lower_;
  double lead_s_ = 0.0, rise_s_ = 0.0;
  std::vector<Rest> rests_;
};

}  // namespace skid
