// Is a reference drivable? Its feed-forward wheel speeds (the body twist through the model's J)
// and their rates against the OCP's bounds, over the whole trajectory: where and by how much it
// leaves them. The controller clamps to the bounds, so a reference outside them is tracked with
// an error the weights cannot remove (a tight turn whose inner wheel would need less than u_min
// leaves the path at the corner). Checked once when the trajectory is loaded.
#pragma once
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/trajectory.hpp"

namespace skid {

enum class FeasibilityBound { kSpeedMin, kSpeedMax, kAccelMin, kAccelMax };

// One stretch of time where one wheel's reference leaves one bound (excursions less than 1 s
// apart are one stretch).
struct FeasibilityViolation {
  double t_begin_s = 0.0, t_end_s = 0.0;  // first and last sample outside the bound
  int wheel = 0;                          // 0 right, 1 left (WheelSpeeds order)
  FeasibilityBound bound = FeasibilityBound::kSpeedMin;
  double worst_t_s = 0.0;  // where it is farthest outside
  double worst = 0.0;      // the reference's value there [rad/s or rad/s^2]
  double limit = 0.0;      // the bound it leaves
  double excess() const { return std::abs(worst - limit); }
};

struct FeasibilityReport {
  double step_s = 0.0;  // sampling step of the check
  std::vector<FeasibilityViolation> violations;  // in time order
  bool feasible() const { return violations.empty(); }
  // Largest excess over the speed bounds [rad/s] and the acceleration bounds [rad/s^2].
  double max_speed_excess_rad_s = 0.0, max_accel_excess_rad_s2 = 0.0;
  // Share of the duration inside some violation (the union of the stretches), 0..1: a reference
  // outside the bounds for much of its length is one the platform leaves (the off-path guard
  // stops it, docs/safety.md).
  double outside_share = 0.0;
};

// The rules of every check of a reference sample's feed-forward wheel speeds u against the
// bounds (check_feasibility, the rescale, the controller's window: ControllerOutput::
// ff_excess_rad_s), in one place.
// Moving: the acceleration bounds count. Forward only: mean wheel speed >= half u_min;
// bidirectional: |mean| >= 0.05 rad/s (half the paper's u_min). Nearly at rest the heading from
// the direction of motion, and so the yaw rate, is ill-conditioned.
bool reference_moving(const WheelSpeeds& u, const OcpParams& ocp);
// Whether the lower speed bound ocp.u_lower() counts at u, with the reference's |dv/dt|
// accel_mps2 (NaN: unknown, not steady). Bidirectional: always (-u_max, a hard bound). Forward
// only: where the turn is too tight for any speed (the slower wheel below u_min / u_max of the
// faster), where the reference holds its speed (|dv/dt| <= 0.01 m/s^2, mean wheel speed >=
// u_min) or where it backs up (mean <= -half u_min); not in the ramps from and to rest: every
// forward-only start passes below u_min, and the controller rides through it.
bool lower_speed_bound_counts(const WheelSpeeds& u, double accel_mps2, const OcpParams& ocp);

// Samples the trajectory every step_s over [0, duration] (wheel accelerations by central
// differences). u_min counts where the turn is too tight for any speed (the slower wheel below
// u_min / u_max of the faster) or where the reference holds its speed (|dv/dt| <= 0.01 m/s^2,
// mean wheel speed >= u_min), not in the ramps from and to rest: every forward-only start
// passes below u_min, and the controller rides through it.
// Below half u_min (mean wheel speed) nothing counts but u_max: nearly at rest the heading from
// the direction of motion, and so the yaw rate, is ill-conditioned.
FeasibilityReport check_feasibility(const Trajectory& trajectory, const Model& model,
                                    const OcpParams& ocp, double step_s = 0.05);

// "feasible within the wheel bounds", or one line per violation:
// "t 12.30-15.10 s: left wheel speed below u_min: 0.04 rad/s against 0.1 (by 0.06) at 13.70 s".
std::string feasibility_text(const FeasibilityReport& report);

// The check with the platform's model and the OCP's bounds, then the policy: true to go on
// (feasible, or kWarn: the report says where); false under kReject when infeasible, with *error
// "trajectory.feasibility: reject: '<name>' leaves the wheel bounds: <first violation> (and N
// more)". *report is filled either way. kRescale is kWarn here (the trajectory is const):
// prepare_reference rescales.
bool check_reference(const Trajectory& trajectory, const PlatformParams& platform,
                     const OcpParams& ocp, FeasibilityPolicy policy, FeasibilityReport* report,
                     std::string* error);


}  // namespace skid
