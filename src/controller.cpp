// NMPC controller (the reference paper's Algorithm 1; docs/architecture.md): reference window
// at t, shifted warm start, one real-time solve, command u*_1; a failed solve falls back to the
// previous plan, shifted.
#include "skid/controller.hpp"
#include "skid/feasibility.hpp"

#include <algorithm>
#include <cmath>


namespace skid {

namespace {
WheelSpeeds clamp(const WheelSpeeds& u, const WheelSpeeds& lo, const WheelSpeeds& hi) {
  return u.cwiseMax(lo).cwiseMin(hi);
}
}  // namespace

std::unique_ptr<Controller> Controller::make(const PlatformParams& platform, const OcpParams& ocp,
                                             const SolverParams& solver,
                                             const Trajectory& trajectory, std::string* error) {
  std::string e;
  if (!platform.IsValid(&e) || !ocp.IsValid(&e) || !solver.IsValid(&e)) {
    if (error) *error = e;
    return nullptr;
  }
  std::unique_ptr<Solver> backend = make_solver(Model(platform), ocp, solver, &e);
  if (!backend) {
    if (error) *error = e.empty() ? "controller: could not make the solver" : e;
    return nullptr;
  }
  return std::unique_ptr<Controller>(
      new Controller(platform, ocp, solver, trajectory, std::move(backend)));
}

Controller::Controller(const PlatformParams& platform, const OcpParams& ocp,
                       const SolverParams& solver, const Trajectory& trajectory,
                       std::unique_ptr<Solver> solver_backend)
    : model_(platform), ocp_(ocp), solver_params_(solver), trajectory_(trajectory),
      floor_(trajectory, model_, ocp), solver_(std::move(solver_backend)) {
  input_.ref.resize(ocp_.horizon);
  fallback_plan_.resize(ocp_.horizon);
  last_command_ = ocp_.u_min;
}

Controller::~Controller() = default;

WheelSpeeds Controller::feed_forward(double t_s) const {
  const ReferenceSample s = trajectory_.sample(t_s);
  const WheelSpeeds u = model_.wheel_speeds(s.speed_mps, s.yaw_rate_radps);
  if (!u.allFinite()) return ocp_.u_min;
  return clamp(u, floor_.at(t_s), ocp_.u_max);
}

void Controller::fill_input(const ControllerInput& in) {
  const int N = ocp_.horizon;
  double excess = 0.0, prev_speed_mps = 0.0;
  // The feed-forward and the solver's model use the same slip (docs/estimation.md).
  input_.slip = in.slip.usable() ? in.slip : ModelSlip();
  model_.set_slip(input_.slip);
  for (int k = 0; k <= N; ++k) {
    // Stage k is k * stage_dt from now; the reference there is where the trajectory clock will
    // have taken it, moving at the clock's rate (the wheels' ratio, the turn, is the path's).
    const double t_k = in.time_s + in.clock.elapsed_s(k * ocp_.stage_dt_s);
    const double rate_k = in.clock.rate_after(k * ocp_.stage_dt_s);
    ReferenceSample s = trajectory_.sample(t_k);
    s.rate *= rate_k;
    s.speed_mps *= rate_k;
    s.yaw_rate_radps *= rate_k;
    const WheelSpeeds lo = floor_.at(t_k);
    input_.ref.u_lo[k] = lo;
    input_.ref.pose[k] = s.pose;
    // With lateral slip the platform crabs: it follows the path tangent with its heading turned
    // by -atan(kl w) (docs/estimation.md), so that is the heading to track.
    input_.ref.pose[k][2] -= std::atan(input_.slip.lateral_slip_gain * s.yaw_rate_radps);
    input_.ref.rate[k] = s.rate;
    const WheelSpeeds u = model_.wheel_speeds(s.speed_mps, s.yaw_rate_radps);
    input_.ref.u_ff[k] = u.allFinite() ? clamp(u, lo, ocp_.u_max) : ocp_.u_min;
    // Counted as the load-time check counts (skid/feasibility.hpp): the lower bound only where
    // it counts (forward only: leaving and reaching rest pass below u_min by design).
    const double dv_mps2 = k > 0 ? std::abs(s.speed_mps - prev_speed_mps) / ocp_.stage_dt_s
                                 : std::nan("");
    prev_speed_mps = s.speed_mps;
    if (u.allFinite()) {
      double e = (u - ocp_.u_max).cwiseMax(0.0).maxCoeff();
      if (lower_speed_bound_counts(u, dv_mps2, ocp_))
        e = std::max(e, (lo - u).cwiseMax(0.0).maxCoeff());
      excess = std::max(excess, e);
    }
  }
  ff_excess_rad_s_ = excess;
  input_.x0 = in.pose;
  // The measured heading may be wrapped; the reference is continuous along the path.
  if (std::isfinite(in.pose[2]) && std::isfinite(input_.ref.pose[0][2]))
    input_.x0[2] = unwrap_near(in.pose[2], input_.ref.pose[0][2]);
  // Projected, so that the pinned u_0 is consistent with the bounds of the other stages.
  input_.u0 = in.wheel_speeds.allFinite() ? clamp(in.wheel_speeds, input_.ref.u_lo[0], ocp_.u_max)
                                          : in.wheel_speeds;
}

SolveSummary Controller::initialise(const ControllerInput& in) {
  SolveSummary s;
  last_time_s_ = in.time_s;
  initialised_ = true;
  fill_input(in);
  // Guess: the reference window moved to start at the measured pose, the feed-forward controls.
  const int N = ocp_.horizon;
  const bool x0_ok = input_.x0.allFinite();
  const Pose d = x0_ok ? Pose(input_.x0 - input_.ref.pose[0]) : Pose::Zero();
  for (int k = 0; k <= N; ++k) fallback_plan_.x[k] = input_.ref.pose[k] + d;
  for (int k = 0; k < N; ++k) fallback_plan_.u[k] = input_.ref.u_ff[k];
  if (input_.u0.allFinite()) fallback_plan_.u[0] = input_.u0;
  solver_->reset(fallback_plan_);
  s = solver_->solve(input_, true);
  if (s.usable() && solver_->plan().all_finite()) fallback_plan_ = solver_->plan();
  return s;
}

ControllerOutput Controller::step(const ControllerInput& in) {
  ControllerOutput out;
  if (!initialised_) initialise(in);
  const double elapsed_s = in.time_s - last_time_s_;
  if (elapsed_s > 0.0 && std::isfinite(elapsed_s)) {
    solver_->shift(elapsed_s);
    fallback_plan_.shift(elapsed_s, ocp_.stage_dt_s);
    last_time_s_ = in.time_s;
  }
  fill_input(in);
  out.solve = solver_->solve(input_, false);
  if (out.solve.usable() && solver_->plan().all_finite()) {
    fallback_plan_ = solver_->plan();  // same sizes: copies without allocating
    consecutive_fallbacks_ = 0;
  } else {
    out.fallback = true;
    ++fallbacks_total_;
    ++consecutive_fallbacks_;
    // The previous accepted plan, already shifted to now, becomes the warm start again.
    solver_->reset(fallback_plan_);
  }
  out.fallbacks_total = fallbacks_total_;
  out.ff_excess_rad_s = ff_excess_rad_s_;
  out.consecutive_fallbacks = consecutive_fallbacks_;

  // u*_1, within the wheel-speed bounds and within one stage of acceleration from u_0.
  WheelSpeeds u = fallback_plan_.u.size() > 1 ? fallback_plan_.u[1] : fallback_plan_.u[0];
  if (!u.allFinite()) u = last_command_;
  // Without a valid wheel-speed measurement the rate bound applies to the last command.
  const WheelSpeeds u_ref = input_.u0.allFinite() ? input_.u0 : last_command_;
  const double dt = ocp_.stage_dt_s;
  u = ocp_.rate_limited(u, u_ref, dt);
  out.command_floor = input_.ref.u_lo[1];  // the stage u*_1 belongs to
  u = clamp(u, out.command_floor, ocp_.u_max);
  if (!u.allFinite()) u = out.command_floor;  // u_min, or 0 at a stop at rest
  out.command = u;
  last_command_ = u;
  return out;
}

namespace {
// One of a plan's per-command sequences at t_s: linear between two commands, the first before
// t0_s (also NaN), the last after the end.
template <typename Seq>
WheelSpeeds sample_at(const CommandPlan& p, const Seq& v, double t_s) {
  if (p.size <= 0) return WheelSpeeds::Constant(std::nan(""));
  const double s = p.stage_dt_s > 0.0 ? (t_s - p.t0_s) / p.stage_dt_s : 0.0;
  if (!(s > 0.0)) return v[0];
  if (s >= p.size - 1) return v[static_cast<std::size_t>(p.size - 1)];
  const int k = static_cast<int>(s);
  const double w = s - k;
  return (1.0 - w) * v[static_cast<std::size_t>(k)] + w * v[static_cast<std::size_t>(k + 1)];
}
}  // namespace

WheelSpeeds CommandPlan::sample(double t_s) const { return sample_at(*this, u, t_s); }
WheelSpeeds CommandPlan::sample_floor(double t_s) const { return sample_at(*this, floor, t_s); }

void Controller::command_plan(double t0_s, CommandPlan* out) const {
  const int n = static_cast<int>(fallback_plan_.u.size());
  out->t0_s = t0_s;
  out->stage_dt_s = ocp_.stage_dt_s;
  out->size = std::min(std::max(n - 1, 1), CommandPlan::kMaxCommands);
  for (int k = 0; k < out->size; ++k) {
    const int stage = std::min(k + 1, n - 1);
    const WheelSpeeds& u = fallback_plan_.u[static_cast<std::size_t>(stage)];
    const WheelSpeeds lo = floor_.at(last_time_s_ + stage * ocp_.stage_dt_s);
    out->floor[static_cast<std::size_t>(k)] = lo;
    out->u[static_cast<std::size_t>(k)] = clamp(u, lo, ocp_.u_max);
  }
}

void Controller::adopt(const Plan& plan, double time_s) {
  fallback_plan_ = plan;  // same sizes: copies without allocating
  solver_->reset(fallback_plan_);
  last_time_s_ = time_s;
  initialised_ = true;
  consecutive_fallbacks_ = 0;
}

}  // namespace skid
