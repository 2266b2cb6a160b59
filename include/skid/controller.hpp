// The NMPC controller: reference window, warm start, solve, command (the reference paper's
// Algorithm 1; docs/architecture.md).
#pragma once
#include <array>
#include <memory>
#include <string>

#include "skid/clock_rate.hpp"
#include "skid/ocp.hpp"
#include "skid/solver.hpp"
#include "skid/trajectory.hpp"
#include "skid/wheel_floor.hpp"

namespace skid {

struct ControllerInput {
  double time_s = 0.0;  // trajectory time
  ClockRate clock;      // how time_s moves over the horizon
  Pose pose = Pose::Zero();              // estimated current pose
  WheelSpeeds wheel_speeds = WheelSpeeds::Zero();  // measured side speeds [rad/s]
  ModelSlip slip;  // estimated slip for the model (Estimator::model_slip(); default: none)
};

struct ControllerOutput {
  WheelSpeeds command = WheelSpeeds::Zero();  // u*_1, clamped to [command_floor, u_max]
  // The lower wheel bound the command was held to: u_lower, released where the reference comes
  // to rest (skid/wheel_floor.hpp). The daemon's own clamp uses the same.
  WheelSpeeds command_floor = WheelSpeeds::Zero();
  bool fallback = false;          // this step used the previous shifted plan
  SolveSummary solve;
  long fallbacks_total = 0;
  long consecutive_fallbacks = 0;
  // The reference window's feed-forward wheel speeds through the model with the current slip
  // (stages where the reference moves): the largest excess over [u_lower, u_max] [rad/s]; 0
  // when the window is drivable. A plant whose slip makes the reference undrivable (a turn too
  // tight for u_min forward only once the ICR expansion is known) shows here, as the window
  // moves, not in the load-time check with the nominal model (skid/feasibility.hpp).
  double ff_excess_rad_s = 0.0;
};

// A plan as a time-stamped command sequence, for a command cycle that runs apart from the solve
// (solver.threading: async, docs/daemon.md): command k is the plan's u*_{k+1}, clamped to
// [floor_k, u_max] (WheelFloor: u_lower, released towards a rest), due at t0_s + k * stage_dt_s, so that at t0_s it is the command a synchronous
// step sends. Between two the command is interpolated linearly; before t0_s it is the first,
// after the last the last. Fixed capacity: copies never allocate.
struct CommandPlan {
  static constexpr int kMaxCommands = 200;  // ocp.horizon <= 200 in the daemon (app_config)
  double t0_s = 0.0;
  double stage_dt_s = 0.1;
  int size = 0;  // 0: no plan
  std::array<WheelSpeeds, kMaxCommands> u{};
  std::array<WheelSpeeds, kMaxCommands> floor{};  // command k's lower bound (WheelFloor)
  WheelSpeeds sample(double t_s) const;
  WheelSpeeds sample_floor(double t_s) const;  // the floors, interpolated as sample() does
};

class Controller {
 public:
  // nullptr and *error (may be null) when the settings are invalid or the solver cannot be
  // made. `trajectory` must outlive the controller.
  static std::unique_ptr<Controller> make(const PlatformParams& platform, const OcpParams& ocp,
                                          const SolverParams& solver,
                                          const Trajectory& trajectory, std::string* error);
  ~Controller();

  // Converged solve from a guess that follows the reference from the measured state.
  SolveSummary initialise(const ControllerInput& in);
  // One real-time step. Never returns a non-finite or out-of-bounds command.
  ControllerOutput step(const ControllerInput& in);

  // The last accepted plan, shifted to the last step's time: what a failed solve falls back to
  // (after a good step, the solver's plan).
  const Plan& fallback_plan() const { return fallback_plan_; }
  // fallback_plan() as commands (CommandPlan), stage 0 at t0_s (the time of the last step's
  // state on the caller's clock). No allocation.
  void command_plan(double t0_s, CommandPlan* out) const;
  // Continue from another controller's converged start-up plan for trajectory time time_s
  // instead of initialise(): it becomes the warm start (duals reset) and the fallback. For the
  // solver of an asynchronous command cycle; the plan must have this controller's horizon.
  void adopt(const Plan& plan, double time_s);
  // The solver's own current plan (its warm start).
  const Plan& solver_plan() const { return solver_->plan(); }
  const Model& model() const { return model_; }
  const OcpParams& ocp() const { return ocp_; }
  // Feed-forward wheel speeds of the reference at time t, within [wheel_floor().at(t), u_max].
  WheelSpeeds feed_forward(double t_s) const;
  const WheelFloor& wheel_floor() const { return floor_; }

 private:
  Controller(const PlatformParams& platform, const OcpParams& ocp, const SolverParams& solver,
             const Trajectory& trajectory, std::unique_ptr<Solver> solver_backend);
  void fill_input(const ControllerInput& in);
  Model model_;
  OcpParams ocp_;
  SolverParams solver_params_;
  const Trajectory& trajectory_;
  WheelFloor floor_;  // the stages' lower wheel bound along trajectory_
  std::unique_ptr<Solver> solver_;  // never null
  OcpInput input_;
  Plan fallback_plan_;
  double last_time_s_ = 0.0;
  bool initialised_ = false;
  long fallbacks_total_ = 0;
  long consecutive_fallbacks_ = 0;
  WheelSpeeds last_command_ = WheelSpeeds::Zero();  // for the rate clamp when u_msr is bad
  double ff_excess_rad_s_ = 0.0;  // of the last fill_input (ControllerOutput::ff_excess_rad_s)
};

}  // namespace skid
