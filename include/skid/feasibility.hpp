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

// One stretch the rescale slowed (docs/rescale.md): original times [t_begin_s, t_end_s], now
// [new_begin_s, new_end_s]; the speed ratio ds/dt of the new schedule down to min_ratio there.
struct RescaleStretch {
  double t_begin_s = 0.0, t_end_s = 0.0;
  double new_begin_s = 0.0, new_end_s = 0.0;
  double min_ratio = 1.0, min_ratio_t_s = 0.0;  // the slowest point (original time)
  double added_s() const { return (new_end_s - new_begin_s) - (t_end_s - t_begin_s); }
};

struct RescaleReport {
  std::vector<RescaleStretch> stretches;
  double added_s = 0.0;  // the whole trajectory's new duration minus its old one
  bool rescaled() const { return !stretches.empty(); }
};

// The same path on a slower schedule (a time map s(t), never faster than the original: 0 <
// ds/dt <= 1) so that its feed-forward wheel speeds stay within [u_lower, u_max] and their rates
// within [du_min, du_max] where the original leaves them, with 10 % margin: the velocity limits
// along the path through the model's J, then a backward pass (can it still slow down in time?)
// and a forward pass (can it speed up that fast?) over the path, in the manner of time-optimal
// path parameterisation. u_min forward only is not a limit slowing can meet (the inner wheel of
// a turn slows with the outer one, a reverse leg stays reversed): it is left out of the limits
// and stays in the feasibility report of the result (warned). The result owns `original`; its
// name is the original's.
std::unique_ptr<Trajectory> rescale_trajectory(std::unique_ptr<Trajectory> original,
                                               const Model& model, const OcpParams& ocp,
                                               RescaleReport* report);

// "not slowed" or one line per stretch:
// "t 20.10-24.00 s (now 20.10-26.30 s): slowed to 45 % at 22.00 s, +2.30 s", then the total.
std::string rescale_text(const RescaleReport& report);

// trajectory.rest_ends: creep (docs/rescale.md, "Starting and stopping forward only"): what
// creep_rest_ends retimed. Times are the original's unless "new".
struct CreepReport {
  bool start = false, end = false;  // which end was retimed
  double start_creep_mps = 0.0, start_accel_mps2 = 0.0;
  double start_join_s = 0.0;      // where the retimed start joins the original schedule
  double start_new_join_s = 0.0;  // ... at this retimed time
  double end_creep_mps = 0.0, end_accel_mps2 = 0.0;
  double end_join_s = 0.0;              // where the retimed end leaves the original schedule
  double end_length_s = 0.0;            // the retimed end's duration (from end_join_s to rest)
  double end_original_length_s = 0.0;   // ... the original's
  double saved_s = 0.0;                 // old duration minus new
  bool retimed() const { return start || end; }
};

// Forward only with u_min > 0: a reference that leaves rest (or comes to rest) slower than the
// creep speed, the slowest at which its slower feed-forward wheel turns at 105 % of u_min on the
// path's curvature there, is retimed at that end: from rest at 90 % of the wheel acceleration
// bound to the creep speed, held until the original schedule is as fast, then the original
// schedule (earlier by the time saved); the end mirrors it. The path, and the heading at rest,
// are the original's. Without it the platform, which cannot go below u_min, runs ahead of the
// reference for the first seconds (the start transient). Bidirectional drives, u_min 0, a
// reverse leg at an end or a turn there too tight for u_min: that end is left as it is. The
// result owns `original` (returned unchanged when nothing is retimed); its name is the
// original's.
std::unique_ptr<Trajectory> creep_rest_ends(std::unique_ptr<Trajectory> original,
                                            const Model& model, const OcpParams& ocp,
                                            CreepReport* report);

// "ends not retimed" or one line per retimed end, then the total.
std::string creep_text(const CreepReport& report);

// The platform's state where a reference begins (docs/references.md, "Ends"): the
// preparation fits the reference's start to it. A process that starts from HOLD (skid-nmpcd at
// start-up, skid-eval's plant) starts at rest.
struct PlatformStart {
  double speed_mps = 0.0;  // along the heading, signed
};

// What ramp_moving_ends did (speeds signed, along the heading).
struct RampReport {
  bool start = false, end = false;   // which end was ramped
  bool too_short = false;            // both ramps do not fit: left as it is (warned)
  double start_speed_mps = 0.0;      // the original's speed at its start
  double from_speed_mps = 0.0;       // the platform's, where the ramp starts
  double end_speed_mps = 0.0;        // the original's speed at its end
  double start_ramp_s = 0.0, end_ramp_s = 0.0;
  double lead_still_s = 0.0, trail_still_s = 0.0;  // standstill dropped at the start, the end
  double added_s = 0.0;              // new duration minus old
  bool ramped() const { return start || end || too_short || lead_still_s > 0.0 || trail_still_s > 0.0; }
};

// A standstill at either end of the reference (within 1 mm and 1 mrad of the end pose) is
// dropped: the platform waits in HOLD or at the end anyway, and forward only it cannot stand in
// RUN. A reference that starts faster than the platform moves (start.speed_mps) begins with a ramp
// from the platform's speed to its own at 90 % of the wheel acceleration bound (its wheel
// speeds at the start through the model), the rest of the schedule later by what the ramp
// loses; one that ends moving comes to rest the same way. Only the schedule changes (a time
// map): the path and its heading are the original's. Returned unchanged when both ends already
// match (a start from rest, a platform already at the speed) or when the ramps do not fit in
// the original (report->too_short). The result owns `original`; its name is the original's.
std::unique_ptr<Trajectory> ramp_moving_ends(std::unique_ptr<Trajectory> original,
                                             const Model& model, const OcpParams& ocp,
                                             const PlatformStart& start, RampReport* report);

// "ends not ramped" or one line per ramped end, then the total.
std::string ramp_text(const RampReport& report);

// How fast a time map's rate tau' may grow [1/s] at reference sample r: the wheel speeds scale
// with tau', so share of the smaller acceleration bound over the faster wheel's speed (through
// the model). +inf at rest. The prepared ends' ramps and the daemon's clock ramp use it.
double time_map_rate_per_s(const ReferenceSample& r, const Model& model, const OcpParams& ocp,
                           double share);

// What prepare_reference did to a reference.
struct ReferencePrep {
  FeasibilityReport feasibility;  // of the reference the run uses (after ramp, rescale, creep)
  RampReport ramp;
  RescaleReport rescale;
  CreepReport creep;
};

// The moving ends ramped to the platform's state (ramp_moving_ends, with `start`); then
// check_reference with config.feasibility; under kRescale, when the check fails, *trajectory
// replaced by rescale_trajectory's result; then under config.rest_ends == kCreep by
// creep_rest_ends' (forward only); prep->feasibility the check of the final reference (what
// none could fix, warned). True to go on. Every process that runs the reference (daemon,
// simulator, replay, skid-eval) calls this, so that they share one schedule.
bool prepare_reference(std::unique_ptr<Trajectory>* trajectory, const PlatformParams& platform,
                       const OcpParams& ocp, const TrajectoryConfig& config, ReferencePrep* prep,
                       std::string* error, const PlatformStart& start = PlatformStart{});

// A process that follows the daemon's schedule (the simulator, replay): prepare_reference
// without refusing (under feasibility: reject the daemon reports the refusal itself).
void follow_reference(std::unique_ptr<Trajectory>* trajectory, const PlatformParams& platform,
                      const OcpParams& ocp, const TrajectoryConfig& config);

// make_trajectory(config) then prepare_reference: the reference a run uses. nullptr and
// *error when the trajectory does not build or prepare_reference refuses it.
std::unique_ptr<Trajectory> make_reference(const PlatformParams& platform, const OcpParams& ocp,
                                           const TrajectoryConfig& config, ReferencePrep* prep,
                                           std::string* error);

// The start-up report of a prepared reference: one line per rescaled stretch, per retimed end
// and per remaining violation, each prefixed by `prefix`; "" when there is nothing to say.
std::string reference_prep_text(const ReferencePrep& prep, const std::string& prefix);

}  // namespace skid
