// The EKF against a moving truth with slip: delayed noisy fixes, the chi-square gate, and the
// consistency of the reported covariance (NEES) over seeds (docs/estimation.md).
#include "skid/estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <deque>
#include <random>

#include <Eigen/LU>

#include "skid/se2.hpp"

namespace skid {
namespace {

// Ground truth independent of the estimator: the slip model of docs/estimation.md driven by
// curving wheel speeds, plus white body-velocity noise of the given densities (what the filter's
// process noise stands for), integrated in 0.1 ms substeps.
struct SlipTruth {
  PlatformParams pp;
  ModelSlip slip;
  double speed_noise = 0.0, yaw_noise = 0.0;  // densities [m/sqrt(s)], [rad/sqrt(s)]
  Pose x = Pose::Zero();
  std::mt19937_64 rng;
  std::normal_distribution<double> n01{0.0, 1.0};
  explicit SlipTruth(uint64_t seed) : rng(seed) {}
  static WheelSpeeds wheels(double t) {
    return WheelSpeeds(0.55 + 0.25 * std::sin(0.5 * t), 0.45 - 0.25 * std::sin(0.3 * t + 1.0));
  }
  void advance(double t, double dt) {
    const int n = 10;
    const double h = dt / n;
    for (int i = 0; i < n; ++i) {
      const WheelSpeeds w = wheels(t + (i + 0.5) * h);
      const double r = pp.wheel_radius_m, c = pp.half_track_m;
      double v = slip.radius_scale * r * (w[0] + w[1]) / 2.0;
      double wz = slip.radius_scale * r * (w[0] - w[1]) / (2.0 * c * slip.icr_expansion);
      double vy = slip.lateral_slip_gain * v * wz;
      v += speed_noise / std::sqrt(h) * n01(rng);
      vy += speed_noise / std::sqrt(h) * n01(rng);
      wz += yaw_noise / std::sqrt(h) * n01(rng);
      x = se2_step(x, v, vy, wz, h);
    }
  }
};

struct Fix { double capture; double delivery; Pose pose; };

struct FilterRun {
  double rms_m = 0, max_m = 0, fix_rms_m = 0;
  double nees_sum = 0;
  long nees_n = 0;
  long rejected = 0;
  ModelSlip slip;
};

// 60 s at 1 kHz, fixes at 20 Hz with 100 ms latency and the filter's own noise model.
// outlier_at_s >= 0: the fix captured then is moved 1 m sideways.
FilterRun RunFilter(uint64_t seed, const EstimatorParams& ep, bool process_noise, double outlier_at_s) {
  SlipTruth truth(seed);
  truth.slip.radius_scale = 0.95;
  truth.slip.icr_expansion = 1.4;
  truth.slip.lateral_slip_gain = 0.12;
  if (process_noise) {
    truth.speed_noise = ep.speed_noise_m_per_sqrt_s;
    truth.yaw_noise = ep.yaw_rate_noise_rad_per_sqrt_s;
  }
  truth.x = Pose(1.0, -2.0, 2.8);
  Estimator est(truth.pp, ep);
  std::mt19937_64 rng(seed * 7919 + 1);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::deque<Fix> in_flight;
  FilterRun out;
  double se = 0, se_fix = 0;
  long n = 0, n_fix = 0;
  const double latency_s = 0.1;
  for (int k = 0; k <= 60000; ++k) {
    const double t = k * 1e-3;
    if (k > 0) truth.advance(t - 1e-3, 1e-3);
    const WheelSpeeds w = SlipTruth::wheels(t) + 0.003 * WheelSpeeds(n01(rng), n01(rng));
    est.add_wheel_speeds(t, w);
    if (k % 50 == 0) {
      Pose z(truth.x.x() + ep.position_noise_m * n01(rng),
             truth.x.y() + ep.position_noise_m * n01(rng),
             wrap_angle(truth.x.z() + ep.heading_noise_rad * n01(rng)));
      if (outlier_at_s >= 0 && std::abs(t - outlier_at_s) < 1e-9) {
        z.x() += -std::sin(truth.x.z());
        z.y() += std::cos(truth.x.z());
      } else if (t >= 10.0) {
        se_fix += (z.head<2>() - truth.x.head<2>()).squaredNorm();
        ++n_fix;
      }
      in_flight.push_back(Fix{t, t + latency_s, z});
    }
    while (!in_flight.empty() && in_flight.front().delivery <= t + 1e-9) {
      est.add_pose(in_flight.front().capture, in_flight.front().pose);
      in_flight.pop_front();
    }
    if (t < 10.0) continue;  // the slip converges first
    const Pose e = est.estimate(t);
    const double ep_m = (e.head<2>() - truth.x.head<2>()).norm();
    se += ep_m * ep_m;
    out.max_m = std::max(out.max_m, ep_m);
    ++n;
    if (k % 1000 == 0) {  // NEES of the pose once a second (nearly independent samples)
      const Eigen::Vector3d err = est.state().head<3>() - truth.x;
      const Eigen::Matrix3d P = est.covariance().topLeftCorner<3, 3>();
      out.nees_sum += err.dot(P.inverse() * err);
      ++out.nees_n;
    }
  }
  out.rms_m = std::sqrt(se / n);
  out.fix_rms_m = std::sqrt(se_fix / n_fix);
  out.rejected = est.fixes_rejected();
  out.slip = est.filter_slip();
  return out;
}

TEST(EstimatorFilter, TracksAMovingTruthWithDelayedNoisyFixes) {
  const FilterRun r = RunFilter(3, EstimatorParams(), false, -1.0);
  std::printf("moving truth, 100 ms latency: RMS %.2f mm, max %.2f mm (fixes: RMS %.2f mm), "
              "rejected %ld, slip %.4f %.3f %.3f\n", 1e3 * r.rms_m, 1e3 * r.max_m,
              1e3 * r.fix_rms_m, r.rejected, r.slip.radius_scale, r.slip.icr_expansion,
              r.slip.lateral_slip_gain);
  // Measured (seed 3): RMS 3.58 mm, max 9.25 mm against fixes of 14.2 mm RMS (ratio 0.25),
  // 2 fixes rejected. Bounds 1.5x (ratio 1.4x).
  EXPECT_LT(r.rms_m, 0.0054);
  EXPECT_LT(r.max_m, 0.014);
  EXPECT_LT(r.rms_m, 0.35 * r.fix_rms_m);
  EXPECT_LE(r.rejected, 5);  // 0.1 % of 1200 consistent fixes: 1.2 expected, P(> 5) < 0.2 %
}

TEST(EstimatorFilter, GatesAOneMetreOutlier) {
  const FilterRun clean = RunFilter(4, EstimatorParams(), false, -1.0);
  const FilterRun r = RunFilter(4, EstimatorParams(), false, 30.0);
  std::printf("1 m outlier at 30 s: rejected %ld (clean run %ld), max %.2f mm (clean %.2f mm)\n",
              r.rejected, clean.rejected, 1e3 * r.max_m, 1e3 * clean.max_m);
  EXPECT_EQ(r.rejected, clean.rejected + 1);
  // Rejected, so the run is the clean one: the estimate never moved towards the outlier.
  EXPECT_NEAR(r.max_m, clean.max_m, 1e-9);
}

TEST(EstimatorFilter, PersistentJumpRestartsThePoseAtTheFixes) {
  // A map jump: every fix from now on is 1 m off. After max_rejected_in_row the filter follows.
  EstimatorParams ep;
  Estimator est(PlatformParams(), ep);
  for (int k = 0; k <= 100; ++k) est.add_wheel_speeds(k * 1e-3, WheelSpeeds(0.0, 0.0));
  ASSERT_TRUE(est.add_pose(0.0, Pose::Zero()));
  long accepted = 0;
  for (int i = 1; i <= ep.max_rejected_in_row; ++i)
    accepted += est.add_pose(i * 1e-3, Pose(1.0, 0.0, 0.0)) ? 1 : 0;
  EXPECT_EQ(accepted, 1);
  EXPECT_EQ(est.fixes_rejected(), ep.max_rejected_in_row);
  EXPECT_EQ(est.gate_resets(), 1);
  EXPECT_NEAR(est.estimate(0.1).x(), 1.0, 1e-12);
}

// With the fix bias (docs/estimation.md, "Biased SLAM"): a relocalisation of the SLAM by 0.5 m is
// not taken into the bias. It is gated for max_rejected_in_row fixes (1 s at 20 Hz), then the
// pose restarts at the fix and the bias at zero: a bounded, documented response.
TEST(EstimatorFilter, RelocalisationWithTheBiasRestartsWithinOneSecond) {
  EstimatorParams ep;
  ep.fix_bias_position_std_m = 0.01;
  ep.fix_bias_heading_std_rad = 0.03;
  Estimator est(PlatformParams(), ep);
  // 5 s at rest with fixes 2 cm and 20 mrad off (a consistent bias), then a jump of 0.5 m.
  const Pose biased(0.02, 0.0, 0.02), jumped(0.52, 0.0, 0.02);
  long gated_before = 0, accepted_after = 0;
  int first_after = -1;
  for (int k = 0; k <= 8000; ++k) {
    const double t = k * 1e-3;
    est.add_wheel_speeds(t, WheelSpeeds(0.0, 0.0));
    if (k % 50 != 0) continue;
    if (t < 5.0) {
      gated_before += est.add_pose(t, biased) ? 0 : 1;
    } else if (est.add_pose(t, jumped)) {
      ++accepted_after;
      if (first_after < 0) first_after = k;
    }
  }
  EXPECT_EQ(gated_before, 0);
  EXPECT_EQ(est.gate_resets(), 1);
  EXPECT_EQ(est.longest_gated_run(), ep.max_rejected_in_row);
  EXPECT_LE(est.longest_gated_run_s(), 1.0 + 1e-9);
  EXPECT_EQ(first_after, 5000 + 50 * (ep.max_rejected_in_row - 1));  // the 20th fix restarts
  EXPECT_EQ(accepted_after, (8000 - first_after) / 50 + 1);
  // At the new fixes again, the bias restarted at zero (then learnt again from the heading).
  EXPECT_NEAR(est.estimate(8.0).x() + est.fix_bias().x(), 0.52, 1e-3);
  EXPECT_NEAR(est.estimate(8.0).x(), 0.52, 0.01);
}

TEST(EstimatorFilter, CovarianceIsConsistentOverSeeds) {
  // The truth moves with the filter's own process noise; the average pose NEES over seeds and
  // times must lie in the two-sided 99 % chi-square interval of its degrees of freedom
  // (3 per sample), approximated by the normal law (n > 1000): 3 (1 +- 2.576 sqrt(2 / n)).
  double sum = 0;
  long n = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const FilterRun r = RunFilter(100 + seed, EstimatorParams(), true, -1.0);
    sum += r.nees_sum;
    n += r.nees_n;
  }
  const double anees = sum / n, dof = 3.0 * n;
  const double half = 3.0 * 2.576 * std::sqrt(2.0 / dof);
  std::printf("NEES over 20 seeds: %.3f (%ld samples; 99 %% interval [%.3f, %.3f])\n", anees, n,
              3.0 - half, 3.0 + half);
  EXPECT_GT(anees, 3.0 - half);
  EXPECT_LT(anees, 3.0 + half);
}

}  // namespace
}  // namespace skid
