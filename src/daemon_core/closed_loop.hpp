// The daemon's cycle in closed loop with the simulated platform, in simulated time: every control
// period the plant steps to the control instant, its wheel speeds and due VSLAM fixes go into
// DaemonCore as skid-nmpcd's intake hands them over, and the core's command goes back to the
// plant. The same core, estimator, controller, clock and command shaping as skid-nmpcd, so every
// table skid-eval and the closed-loop tests print comes from the platform's code
// (docs/architecture.md, "One cycle"). Deterministic for a seed.
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "app_config/app_config.hpp"
#include "daemon_core/core.hpp"
#include "daemon_core/gate_summary.hpp"
#include "skid/config.hpp"
#include "skid/metrics.hpp"

namespace skid {

struct ClosedLoopResult {
  std::string name;
  std::string error;  // non-empty: the run could not start (controller, no VSLAM fix)
  // Cycles from the first RUN command to the end of the run (FINISHED, the duration, or the
  // limit of a run that never finishes); every figure below is over them.
  long cycles = 0;
  ErrorStats position_error_m;           // against ground truth
  ErrorStats position_error_measured_m;  // against the estimated (measured) pose
  ErrorStats heading_error_rad;
  ErrorStats velocity_error_mps;         // |true speed - reference speed|
  // The same after the start transient (time since the first RUN command >= kSettleS).
  static constexpr double kSettleS = 10.0;
  ErrorStats position_error_settled_m;
  ErrorStats velocity_error_settled_mps;
  // Signed along-track error (true minus reference position, along the reference heading:
  // > 0 ahead of it), summed over the cycles: a plant whose wheels roll farther or shorter than
  // the model's shows as a mean lead or lag, which RMS alone does not tell from noise.
  double along_track_error_sum_m = 0.0;
  double mean_along_track_error_m() const {
    return cycles > 0 ? along_track_error_sum_m / static_cast<double>(cycles) : 0.0;
  }
  double along_track_error_settled_sum_m = 0.0;  // the same after kSettleS
  double mean_along_track_error_settled_m() const {
    const long n = position_error_settled_m.count();
    return n > 0 ? along_track_error_settled_sum_m / static_cast<double>(n) : 0.0;
  }
  LatencyHistogram cycle_time_us{100000};  // DaemonCore::cycle, wall clock (measurement only)
  // Sent commands outside the bounds: in RUN below the floor of their stage or above u_max; in
  // DECEL beyond the command before (the ramp only goes towards 0).
  long commands_out_of_bounds = 0;
  // RUN cycles whose reference window, through the model with the estimated slip, leaves the
  // wheel bounds (CoreCounters::kReferenceExcessRadS), and the worst.
  long ff_outside_cycles = 0;
  double ff_excess_max_rad_s = 0.0;
  double max_command_rate_rad_s2 = 0.0;  // max |u*_1 - u_0| / stage dt over RUN (the controller's)
  // max |u(t) - u(t - T)| / T of the commands sent to the plant (docs/safety.md, "Rate limit"); a
  // first RUN command against the measured wheel speeds projected into the bounds.
  double max_stream_rate_rad_s2 = 0.0;
  // The first RUN command of every start against the measured wheel speeds projected into the
  // bounds, the largest step (the rate limit allows du * T).
  double first_command_step_rad_s = 0.0;
  // Every entry into RUN (start, recovery, resume): the estimate's errors against the reference
  // it joins, the largest, and the start gate's limits they must stay within.
  long run_entries = 0;
  double run_entry_position_error_m = 0.0, run_entry_heading_error_rad = 0.0;
  double gate_max_position_error_m = 0.0, gate_max_heading_error_rad = 0.0;
  long fallbacks = 0;
  long non_finite = 0;  // non-finite commands sent (the core never sends one)
  // RUN cycles the trajectory clock waited for a bidirectional turn in place (StartAlignment).
  long align_wait_cycles = 0;
  double init_solve_time_us = 0.0;  // the first start-up solve
  int init_iterations = 0;
  // QPs of the real-time steps (rti; zero for Ipopt): iterations summed, worst final residuals.
  long qp_iterations = 0;
  double qp_max_res_stationarity = 0.0;
  double qp_max_res_primal = 0.0;
  double qp_max_mu = 0.0;
  // Estimator at the end of the run (docs/estimation.md): slip handed to the model, pose std
  // [m, m, rad] from the covariance, the fix noise in use [m, rad] (Estimator::fix_noise_std),
  // fixes used and rejected by the gate, the longest run of gated fixes (count, and the time it
  // kept the filter on odometry alone), gate restarts and the fix bias [m, m, rad].
  ModelSlip slip;
  Vec3 pose_std = Vec3::Zero();
  Vec2 fix_noise_std = Vec2::Zero();
  long fixes_used = 0, fixes_rejected = 0;
  long longest_gated_run = 0, gate_resets = 0;
  double longest_gated_run_s = 0.0;
  Vec3 fix_bias = Vec3::Zero();
  // The core's record, as skid-nmpcd's summary has it (docs/daemon.md, "Summary"): its mode
  // changes (times in simulated seconds), the start gate, the state it ended in.
  std::vector<ModeChange> mode_changes;
  long mode_changes_dropped = 0;
  GateSummary gate;
  State final_state = State::kWaitData;
  long run_cycles = 0;
};

// Runs the prepared `trajectory` with the daemon's cycle (`safety`: safety_params of the config)
// at sim.control_rate_hz. `log` (may be null) gets a CSV row per cycle (closed_loop_csv_header).
ClosedLoopResult run_closed_loop(const SkidConfig& config, const SafetyParams& safety,
                                 const Trajectory& trajectory, std::FILE* log);
// The daemon section of `config` as skid-nmpcd runs it (safety_params).
ClosedLoopResult run_closed_loop(const AppConfig& config, const Trajectory& trajectory,
                                 std::FILE* log);
const char* closed_loop_csv_header();

}  // namespace skid
