// A recorded SLAM error in closed loop (docs/vslam-error.md, docs/estimation.md "Biased SLAM"):
// ORB-SLAM2's error on TUM RGB-D fr2_desk replayed into the fixes at 1x and 3x on the 12 m
// circle, the estimator with the fix bias and the SLAM's heading noise (docs/estimation.md,
// "Biased SLAM"). At 3x the ground-truth error after the start stays within 1.1 times the part of
// the SLAM error below 0.5 Hz (which no estimator can tell from the platform's motion) and no run
// of gated fixes keeps the filter on odometry alone for more than 1 s; at 1x it is not worse than
// the white-noise filter's. Simulated time, deterministic.
#include <gtest/gtest.h>

#include <string>

#include "daemon_core/closed_loop.hpp"
#include "support/closed_loop_safety.hpp"
#include "skid/config.hpp"
#include "skid/reference.hpp"

namespace {

const std::string kSource = SKID_SOURCE_DIR;
// The series' part below 0.5 Hz at 1x, position RMS (docs/vslam-error.md).
constexpr double kLowPartRmsM = 0.00769;
// The filter without the bias at 1x, settled position RMS (docs/estimation.md, "Biased SLAM").
constexpr double kBefore1xRmsM = 0.0093;

skid::ClosedLoopResult run_slam(double scale, bool bias) {
  skid::AppConfig cfg;
  cfg.solver.backend = skid::SolverBackend::kRti;
  cfg.trajectory.name = "circle";
  cfg.plant.vslam_error_file = kSource + "/config/vslam-errors/fr2_desk_orb.csv";
  cfg.plant.vslam_error_scale = scale;
  // The series holds the SLAM's own fast noise: no white noise on top.
  cfg.plant.vslam_position_noise_m = 0.0;
  cfg.plant.vslam_heading_noise_rad = 0.0;
  // The estimator for this SLAM: its heading error (11 mrad RMS at 1x) is far above the white
  // default, and its slow error is the bias (docs/estimation.md, "Biased SLAM").
  cfg.estimator.heading_noise_rad = 0.02;
  if (bias) {
    cfg.estimator.fix_bias_position_std_m = 0.01;
    cfg.estimator.fix_bias_position_tau_s = 60.0;
    cfg.estimator.fix_bias_heading_std_rad = 0.03;
    cfg.estimator.fix_bias_heading_tau_s = 300.0;
  }
  std::string error;
  EXPECT_TRUE(skid::validate(cfg, &error)) << error;
  skid::ReferencePrep prep;
  auto traj = skid::make_reference(cfg.platform, cfg.ocp, cfg.trajectory, &prep, &error);
  EXPECT_TRUE(traj) << error;
  if (!traj) return {};
  skid::ClosedLoopResult r = skid::run_closed_loop(cfg, *traj, nullptr);
  skid::expect_safe(r, cfg.ocp);
  return r;
}

void expect_no_long_gating(const skid::ClosedLoopResult& r) {
  EXPECT_LE(r.longest_gated_run_s, 1.0);
  EXPECT_EQ(r.gate_resets, 0);
}

TEST(ClosedLoopSlam, RecordedErrorAt1x) {
  const skid::ClosedLoopResult r = run_slam(1.0, true);
  const double rms = r.position_error_settled_m.rms();
  EXPECT_LE(rms, kBefore1xRmsM) << "settled position RMS " << rms;
  expect_no_long_gating(r);
}

TEST(ClosedLoopSlam, RecordedErrorAt3x) {
  const skid::ClosedLoopResult r = run_slam(3.0, true);
  const double rms = r.position_error_settled_m.rms();
  EXPECT_LE(rms, 1.1 * 3.0 * kLowPartRmsM) << "settled position RMS " << rms;
  expect_no_long_gating(r);
}

// Without the bias state the 3x run misses the goals (the fixes are gated for seconds): the test
// above is one that fails when the bias is taken out.
TEST(ClosedLoopSlam, WithoutTheBiasStateThe3xRunFails) {
  const skid::ClosedLoopResult r = run_slam(3.0, false);
  EXPECT_TRUE(r.longest_gated_run_s > 1.0 ||
              r.position_error_settled_m.rms() > 1.1 * 3.0 * kLowPartRmsM)
      << "gated " << r.longest_gated_run_s << " s, RMS " << r.position_error_settled_m.rms();
}

}  // namespace
