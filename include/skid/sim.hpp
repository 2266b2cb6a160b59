// The closed loop in simulated time: plant, sensors, estimator and controller at their rates,
// deterministic for a seed. Shared by skid-eval and the closed-loop tests.
#pragma once
#include <cstdio>
#include <string>

#include "skid/config.hpp"
#include "skid/metrics.hpp"

namespace skid {

struct ClosedLoopResult {
  std::string name;
  std::string error;  // non-empty: the run could not start (solver, no VSLAM fix)
  long cycles = 0;
  ErrorStats position_error_m;           // against ground truth
  ErrorStats position_error_measured_m;  // against the estimated (measured) pose
  ErrorStats heading_error_rad;
  ErrorStats velocity_error_mps;         // |true speed - reference speed|
  // The same after the start transient (trajectory time >= kSettleS).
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
  LatencyHistogram cycle_time_us{100000};
  long commands_out_of_bounds = 0;
  // Cycles whose reference window, through the model with the estimated slip, leaves the
  // wheel bounds by more than kFfExcessRadS (ControllerOutput::ff_excess_rad_s), and the worst.
  static constexpr double kFfExcessRadS = 0.005;
  long ff_outside_cycles = 0;
  double ff_excess_max_rad_s = 0.0;
  double max_command_rate_rad_s2 = 0.0;  // max |u*_1 - u_0| / dt over the run (the controller's)
  // max |u(t) - u(t - T)| / T of the commands sent to the plant, rate-limited as the daemon's
  // stream (docs/safety.md, "Rate limit"); the first against the measured wheel speeds.
  double max_stream_rate_rad_s2 = 0.0;
  long fallbacks = 0;
  long non_finite = 0;
  // Cycles the trajectory clock waited at the start for a bidirectional turn in place
  // (StartAlignment, drive.align_heading_rad).
  long align_wait_cycles = 0;
  double init_solve_time_us = 0.0;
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
};

// Runs one trajectory. `log` (may be null) gets CSV rows at every control cycle.
ClosedLoopResult run_closed_loop(const SkidConfig& config, const Trajectory& trajectory,
                                 std::FILE* log);
const char* closed_loop_csv_header();

}  // namespace skid
