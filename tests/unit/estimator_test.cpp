// Pose estimator: odometry replay, latency compensation, fix ordering, heading continuity, ring.
#include "skid/estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <random>
#include <stdexcept>

namespace skid {
namespace {

// Ground truth independent of the estimator: the kinematic ODE integrated with RK4 (substeps).
struct Truth {
  PlatformParams pp;
  Pose x = Pose::Zero();
  double t = 0.0;
  double w_amp = 0.25;         // wheel-speed modulation: a curving path
  double w_mean_diff = 0.1;    // mean right - left [rad/s]
  WheelSpeeds wheels(double s) const {
    return WheelSpeeds(0.5 + w_mean_diff / 2 + w_amp * std::sin(0.9 * s),
                       0.5 - w_mean_diff / 2 - w_amp * std::sin(0.6 * s + 1.0));
  }
  Vec3 f(const Pose& p, double s) const {
    const WheelSpeeds w = wheels(s);
    const double v = pp.wheel_radius_m * (w[0] + w[1]) / 2.0;
    const double wz = pp.wheel_radius_m * (w[0] - w[1]) / (2.0 * pp.half_track_m);
    return Vec3(v * std::cos(p.z()), v * std::sin(p.z()), wz);
  }
  void advance(double dt) {
    const int n = 4;
    const double h = dt / n;
    for (int i = 0; i < n; ++i) {
      const Vec3 k1 = f(x, t), k2 = f(x + h / 2 * k1, t + h / 2);
      const Vec3 k3 = f(x + h / 2 * k2, t + h / 2), k4 = f(x + h * k3, t + h);
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      t += h;
    }
  }
};

struct Fix { double capture; double delivery; Pose pose; };

TEST(EstimatorParams, DefaultsValidAndErrorsNameTheKey) {
  EstimatorParams p;
  std::string err;
  EXPECT_TRUE(p.IsValid(&err)) << err;
  p.history_s = 0.0;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_EQ(err, "estimator.history_s: must be finite and > 0, got 0");
  p = EstimatorParams();
  p.wheel_rate_hz = 0;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_EQ(err, "estimator.wheel_rate_hz: must be >= 1, got 0");
  p = EstimatorParams();
  p.max_odometry_gap_s = std::nan("");
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("estimator.max_odometry_gap_s"), std::string::npos);
  p = EstimatorParams();
  p.history_s = 1e9;  // would allocate 1e12 samples
  EXPECT_FALSE(p.IsValid(&err));
  p.history_s = -1;
  EXPECT_THROW(Estimator(PlatformParams(), p), std::invalid_argument);
}

TEST(Estimator, NoPoseBeforeFirstFix) {
  Estimator est{PlatformParams(), EstimatorParams()};
  for (int k = 1; k <= 100; ++k) est.add_wheel_speeds(k * 1e-3, WheelSpeeds(0.5, 0.5));
  EXPECT_FALSE(est.has_pose());
  EXPECT_EQ(est.estimate(0.1), Pose::Zero());
  // The first fix is still compensated with the odometry recorded before it arrived.
  ASSERT_TRUE(est.add_pose(0.05, Pose(1.0, 0.0, 0.0)));
  EXPECT_TRUE(est.has_pose());
  const double v = PlatformParams().wheel_radius_m * 0.5;
  EXPECT_NEAR(est.estimate(0.1).x(), 1.0 + v * 0.05, 1e-12);
  est.reset();
  EXPECT_FALSE(est.has_pose());
  EXPECT_EQ(est.estimate(0.1), Pose::Zero());
}

TEST(Estimator, OdometryMatchesExactArcForConstantTwist) {
  PlatformParams pp;
  EstimatorParams ep;
  ep.history_s = 5.0;
  Estimator est(pp, ep);
  const Pose x0(1.0, 2.0, 0.5);
  const WheelSpeeds w(0.5, 0.3);
  const double v = pp.wheel_radius_m * (w[0] + w[1]) / 2.0;
  const double wz = pp.wheel_radius_m * (w[0] - w[1]) / (2.0 * pp.half_track_m);
  auto exact = [&](double t) {
    const double a = x0.z() + wz * t, R = v / wz;
    return Pose(x0.x() + R * (std::sin(a) - std::sin(x0.z())),
                x0.y() - R * (std::cos(a) - std::cos(x0.z())), a);
  };
  ASSERT_TRUE(est.add_wheel_speeds(0.0, w));
  ASSERT_TRUE(est.add_pose(0.0, x0));
  for (int k = 1; k <= 4000; ++k) ASSERT_TRUE(est.add_wheel_speeds(k * 1e-3, w));
  EXPECT_LT((est.estimate(4.0) - exact(4.0)).norm(), 1e-9);
  EXPECT_LT((est.estimate(2.5004) - exact(2.5004)).norm(), 1e-9);  // replayed, between samples
  EXPECT_LT((est.estimate(4.03) - exact(4.03)).norm(), 1e-9);      // held twist, within the gap
  // Past the gap limit (0.05 s) the estimate stops moving.
  EXPECT_LT((est.estimate(5.0) - exact(4.0 + ep.max_odometry_gap_s)).norm(), 1e-9);
}

TEST(Estimator, LatencyCompensationBeatsTheRawFix) {
  const double latency_s = 0.1, fix_period_s = 0.05;
  Truth truth;
  truth.x = Pose(0.0, 0.0, 2.8);  // the heading crosses pi: fixes arrive wrapped
  truth.w_mean_diff = 0.2;
  Estimator est(truth.pp, EstimatorParams());
  // The same inputs with every fix taken as 20 ms fresher than it is (under-compensation).
  Estimator late(truth.pp, EstimatorParams());
  double se_late = 0;
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::deque<Fix> in_flight;
  Pose raw = Pose::Zero();
  bool have_raw = false;
  double se_comp = 0, se_raw = 0, max_comp = 0;
  long n = 0;
  for (int k = 0; k <= 30000; ++k) {  // 30 s at 1 kHz
    if (k > 0) truth.advance(1e-3);
    const double t = k * 1e-3;
    const WheelSpeeds w = truth.wheels(t);
    const WheelSpeeds w_meas = w + 0.005 * WheelSpeeds(n01(rng), n01(rng));
    est.add_wheel_speeds(t, w_meas);
    late.add_wheel_speeds(t, w_meas);
    if (k % static_cast<int>(fix_period_s * 1000) == 0) {
      const Pose noisy(truth.x.x() + 0.005 * n01(rng), truth.x.y() + 0.005 * n01(rng),
                       wrap_angle(truth.x.z() + 0.002 * n01(rng)));
      in_flight.push_back(Fix{t, t + latency_s, noisy});
    }
    while (!in_flight.empty() && in_flight.front().delivery <= t + 1e-9) {
      EXPECT_TRUE(est.add_pose(in_flight.front().capture, in_flight.front().pose));
      late.add_pose(in_flight.front().capture + 0.02, in_flight.front().pose);
      raw = in_flight.front().pose;
      have_raw = true;
      in_flight.pop_front();
    }
    if (!have_raw || t < 1.0) continue;
    const double e_comp = (est.estimate(t).head<2>() - truth.x.head<2>()).norm();
    const double e_raw = (raw.head<2>() - truth.x.head<2>()).norm();
    se_comp += e_comp * e_comp;
    se_late += (late.estimate(t).head<2>() - truth.x.head<2>()).squaredNorm();
    se_raw += e_raw * e_raw;
    max_comp = std::max(max_comp, e_comp);
    EXPECT_NEAR(est.estimate(t).z(), truth.x.z(), 0.02);  // unwrapped, continuous heading
    ++n;
  }
  const double rms_comp = std::sqrt(se_comp / n), rms_raw = std::sqrt(se_raw / n);
  const double rms_late = std::sqrt(se_late / n);
  std::printf("under-compensated by 20 ms: RMS %.2f mm\n", rms_late * 1e3);
  // Raw: about speed * (latency + half a fix period) = 0.25 m/s * 0.125 s ~ 3 cm.
  EXPECT_GT(rms_raw, 0.02);
  // Measured (seed 42): RMS 2.36 mm, max 5.39 mm, ratio to the raw fix 0.070; the same fixes
  // taken 20 ms fresher than they are: RMS 6.06 mm. Bounds 1.5x the measurement, below that.
  EXPECT_LT(rms_comp, 0.0035) << "comp " << rms_comp << " raw " << rms_raw;
  EXPECT_LT(rms_comp, 0.1 * rms_raw) << "comp " << rms_comp << " raw " << rms_raw;
  EXPECT_LT(max_comp, 0.008);
  EXPECT_GT(rms_late, 0.0035) << "a 20 ms under-compensation must fail the bound above";
  std::printf("latency %.0f ms: position RMS compensated %.2f mm (max %.2f mm), raw fix %.2f mm "
              "(ratio %.3f)\n", latency_s * 1e3, rms_comp * 1e3, max_comp * 1e3, rms_raw * 1e3,
              rms_comp / rms_raw);
  EXPECT_GT(truth.x.z(), M_PI + 1.0);  // the heading went well past pi
}

TEST(Estimator, OutOfOrderAndNonFiniteInputsRejected) {
  Estimator est{PlatformParams(), EstimatorParams()};
  for (int k = 0; k <= 1000; ++k) ASSERT_TRUE(est.add_wheel_speeds(k * 1e-3, WheelSpeeds(0.4, 0.2)));
  ASSERT_TRUE(est.add_pose(0.8, Pose(1.0, 1.0, 0.2)));
  const Pose before = est.estimate(1.0);
  EXPECT_FALSE(est.add_pose(0.7, Pose(5.0, 5.0, 1.0)));  // older than the newest fix
  EXPECT_FALSE(est.add_pose(0.8, Pose(5.0, 5.0, 1.0)));  // same capture time
  EXPECT_FALSE(est.add_pose(0.9, Pose(std::nan(""), 0.0, 0.0)));
  EXPECT_FALSE(est.add_pose(std::nan(""), Pose(5.0, 5.0, 1.0)));
  EXPECT_EQ(est.estimate(1.0), before);
  EXPECT_EQ(est.last_fix_capture_s(), 0.8);

  EXPECT_FALSE(est.add_wheel_speeds(1.001, WheelSpeeds(std::nan(""), 0.2)));
  EXPECT_FALSE(est.add_wheel_speeds(std::numeric_limits<double>::infinity(), WheelSpeeds(0, 0)));
  EXPECT_FALSE(est.add_wheel_speeds(1.0, WheelSpeeds(9.0, 9.0)));   // not increasing
  EXPECT_FALSE(est.add_wheel_speeds(0.5, WheelSpeeds(9.0, 9.0)));   // going back in time
  EXPECT_EQ(est.last_wheel_time_s(), 1.0);
  EXPECT_EQ(est.last_wheel_speeds(), WheelSpeeds(0.4, 0.2));
  EXPECT_EQ(est.estimate(1.0), before);
  EXPECT_TRUE(est.estimate(1.0).allFinite());
  EXPECT_TRUE(est.add_pose(0.9, Pose(1.0, 1.0, 0.2)));  // a newer fix is taken
  EXPECT_NE(est.estimate(1.0), before);
}

TEST(Estimator, HeadingStaysContinuousAcrossPi) {
  PlatformParams pp;
  Estimator est(pp, EstimatorParams());
  const WheelSpeeds w(0.9, 0.1);  // turning left
  const double wz = pp.wheel_radius_m * (w[0] - w[1]) / (2.0 * pp.half_track_m);
  const double v = pp.wheel_radius_m * (w[0] + w[1]) / 2.0;
  const double a0 = 3.0;
  double prev = a0;
  for (int k = 0; k <= 20000; ++k) {
    const double t = k * 1e-3;
    est.add_wheel_speeds(t, w);
    if (k % 50 == 0 && k >= 150) {
      const double tc = t - 0.1;
      // The true pose on the circle (radius v / wz), heading wrapped as a VSLAM's.
      const double R = v / wz, a = a0 + wz * tc;
      ASSERT_TRUE(est.add_pose(tc, Pose(R * (std::sin(a) - std::sin(a0)),
                                        -R * (std::cos(a) - std::cos(a0)), wrap_angle(a))));
    } else if (k == 0) {
      ASSERT_TRUE(est.add_pose(0.0, Pose(0.0, 0.0, a0)));
    }
    const double a = est.estimate(t).z();
    EXPECT_LT(std::abs(a - prev), 1e-3) << "jump at t = " << t;
    prev = a;
  }
  EXPECT_NEAR(prev, a0 + wz * 20.0, 1e-6);
  EXPECT_GT(prev, 2.0 * M_PI);  // crossed pi, on into the next turn
}

TEST(Estimator, FixIsWeighedByTheCovariances) {
  // At rest (no process noise enters without time) the update is the scalar Kalman gain
  // P / (P + R) per axis, P = R after the first fix: the second fix moves the estimate halfway.
  EstimatorParams ep;
  ep.speed_noise_m_per_sqrt_s = 0.0;
  ep.yaw_rate_noise_rad_per_sqrt_s = 0.0;
  ep.gate_chi2 = 1e12;
  Estimator est(PlatformParams(), ep);
  for (int k = 0; k <= 200; ++k) est.add_wheel_speeds(k * 1e-3, WheelSpeeds(0.0, 0.0));
  ASSERT_TRUE(est.add_pose(0.1, Pose(1.0, 2.0, 0.5)));  // the first fix is taken as is
  EXPECT_EQ(est.estimate(0.2), Pose(1.0, 2.0, 0.5));
  ASSERT_TRUE(est.add_pose(0.15, Pose(1.02, 2.0, 0.5 + 2.0 * M_PI - 0.004)));  // heading wrapped
  const Pose e = est.estimate(0.2);
  EXPECT_NEAR(e.x(), 1.01, 1e-12);
  EXPECT_NEAR(e.y(), 2.0, 1e-12);
  EXPECT_NEAR(e.z(), 0.498, 1e-12);  // unwrapped first, then weighed
  // Covariance after the second fix: R / 2 on the pose.
  EXPECT_NEAR(est.covariance()(0, 0), 0.5 * ep.position_noise_m * ep.position_noise_m, 1e-15);
  EXPECT_NEAR(est.covariance()(2, 2), 0.5 * ep.heading_noise_rad * ep.heading_noise_rad, 1e-15);
  ep.position_noise_m = 0.0;
  std::string err;
  EXPECT_FALSE(ep.IsValid(&err));
  EXPECT_EQ(err, "estimator.position_noise_m: must be finite and > 0, got 0");
}

TEST(Estimator, LongGapIsNotIntegrated) {
  Estimator est{PlatformParams(), EstimatorParams()};
  est.add_wheel_speeds(0.0, WheelSpeeds(0.5, 0.5));
  est.add_pose(0.0, Pose::Zero());
  est.add_wheel_speeds(0.01, WheelSpeeds(0.5, 0.5));
  const Pose at_gap_start = est.estimate(0.01);
  EXPECT_GT(at_gap_start.x(), 0.0);
  est.add_wheel_speeds(0.5, WheelSpeeds(0.5, 0.5));  // 0.49 s without data (> 0.05 s)
  EXPECT_EQ(est.estimate(0.5), at_gap_start);
  EXPECT_EQ(est.estimate(0.3), at_gap_start);
  est.add_wheel_speeds(0.501, WheelSpeeds(0.5, 0.5));
  EXPECT_NEAR(est.estimate(0.501).x(), at_gap_start.x() + 0.25 * 0.001, 1e-12);
}

TEST(Estimator, RingWrapAroundStaysExact) {
  // Noise-free wheels and fixes: the estimate must follow the truth after many wrap-arounds
  // of a short ring, and fixes older than the history are counted.
  Truth truth;
  EstimatorParams ep;
  ep.history_s = 0.25;
  Estimator est(truth.pp, ep);
  ASSERT_EQ(est.capacity(), 252);
  const double latency_s = 0.1;
  std::deque<Fix> in_flight;
  double max_err = 0;
  for (int k = 0; k <= 60000; ++k) {  // 60 s: ~240 wrap-arounds
    if (k > 0) truth.advance(1e-3);
    const double t = k * 1e-3;
    ASSERT_TRUE(est.add_wheel_speeds(t, truth.wheels(t)));
    if (k % 50 == 0) in_flight.push_back(Fix{t, t + latency_s, truth.x});
    while (!in_flight.empty() && in_flight.front().delivery <= t + 1e-9) {
      ASSERT_TRUE(est.add_pose(in_flight.front().capture, in_flight.front().pose));
      in_flight.pop_front();
    }
    if (t > 0.5) max_err = std::max(max_err, (est.estimate(t) - truth.x).norm());
  }
  EXPECT_LT(max_err, 1e-6);
  EXPECT_EQ(est.fixes_older_than_history(), 0);

}

TEST(Estimator, FixOlderThanHistoryIsTakenAndCounted) {
  EstimatorParams ep;
  ep.history_s = 0.05;  // shorter than the latency: compensation can only be partial
  Estimator est{PlatformParams(), ep};
  for (int k = 0; k <= 1000; ++k) est.add_wheel_speeds(k * 1e-3, WheelSpeeds(0.5, 0.5));
  EXPECT_TRUE(est.add_pose(0.9, Pose::Zero()));
  EXPECT_EQ(est.fixes_older_than_history(), 1);
  // Only the recorded 0.051 s of odometry is replayed.
  EXPECT_NEAR(est.estimate(1.0).x(), 0.25 * 0.051, 1e-12);
}

}  // namespace
}  // namespace skid
