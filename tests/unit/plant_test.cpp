// Simulated platform: drive dynamics, low-level loop, kinematics with and without slip, sensors.
#include "skid/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace skid {
namespace {

PlantParams Quiet() {  // no noise, no dropouts: for the deterministic-physics tests
  PlantParams p;
  p.wheel_speed_noise_rad_s = 0.0;
  p.vslam_position_noise_m = 0.0;
  p.vslam_heading_noise_rad = 0.0;
  p.vslam_dropout_probability = 0.0;
  return p;
}

PlantParams NoSlip(PlantParams p) {
  p.icr_expansion = 1.0;
  p.lateral_slip_gain = 0.0;
  p.longitudinal_slip = 0.0;
  return p;
}

void Advance(Plant* plant, double seconds) {
  const long n = std::lround(seconds * 1000.0);
  for (long i = 0; i < n; ++i) plant->step();
}

TEST(PlantParams, DefaultsValidAndErrorsNameTheKey) {
  PlantParams p;
  std::string err;
  EXPECT_TRUE(p.IsValid(&err)) << err;

  p.vslam_rate_hz = 0.0;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_EQ(err, "plant.vslam_rate_hz: must be finite and > 0, got 0");

  p = PlantParams();
  p.drive_time_constant_s = std::nan("");
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("plant.drive_time_constant_s: must be finite"), std::string::npos) << err;

  p = PlantParams();
  p.vslam_dropout_probability = 1.5;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("plant.vslam_dropout_probability"), std::string::npos) << err;

  p = PlantParams();
  p.icr_expansion = 0.9;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("plant.icr_expansion"), std::string::npos) << err;

  p = PlantParams();
  p.vslam_latency_s = 10.0;  // would overflow the pending-fix ring at 20 Hz
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("plant.vslam_latency_s"), std::string::npos) << err;

  p = PlantParams();
  p.wheel_radius_m = -1.0;
  EXPECT_THROW(Plant(p, Pose::Zero()), std::invalid_argument);
}

TEST(PlantDrive, OpenLoopDriveIsAFirstOrderLag) {
  // No feedback, exact dead-zone compensation, no acceleration limit: w(t) = sp (1 - e^(-t/tau)).
  PlantParams p = Quiet();
  p.vel_kp = 0.0;
  p.vel_ki = 0.0;
  p.dead_zone_compensation_rad_s = p.drive_dead_zone_rad_s;
  p.drive_max_accel_rad_s2 = 1e6;
  Plant plant(p, Pose::Zero());
  plant.set_command(WheelSpeeds(0.5, 0.3));
  Advance(&plant, p.drive_time_constant_s);
  const double f = 1.0 - std::exp(-1.0);
  EXPECT_NEAR(plant.true_wheel_speeds()[0], 0.5 * f, 1e-9);
  EXPECT_NEAR(plant.true_wheel_speeds()[1], 0.3 * f, 1e-9);
}

TEST(PlantDrive, StepResponseShowsLagAndReachesSetpoint) {
  PlantParams p = Quiet();
  Plant plant(p, Pose::Zero());
  const double sp = 0.5;
  plant.set_command(WheelSpeeds(sp, sp));
  double prev = 0.0, max_accel = 0.0, peak = 0.0, w_at_100ms = -1.0;
  for (int k = 1; k <= 4000; ++k) {
    plant.step();
    const double w = plant.true_wheel_speeds()[0];
    max_accel = std::max(max_accel, std::abs(w - prev) * 1000.0);
    peak = std::max(peak, w);
    prev = w;
    if (k == 100) w_at_100ms = w;
  }
  // Lag: far from the setpoint after 0.1 s (the acceleration limit alone allows 0.2 rad/s).
  EXPECT_GT(w_at_100ms, 0.05);
  EXPECT_LT(w_at_100ms, 0.7 * sp);
  EXPECT_LE(max_accel, p.drive_max_accel_rad_s2 * (1.0 + 1e-9));
  EXPECT_LT(peak, 1.1 * sp);  // anti-windup keeps the overshoot small
  EXPECT_NEAR(plant.true_wheel_speeds()[0], sp, 1e-3);
  EXPECT_NEAR(plant.true_wheel_speeds()[1], sp, 1e-3);
}

TEST(PlantDrive, SaturatesAtMaxSpeed) {
  PlantParams p = Quiet();
  Plant plant(p, Pose::Zero());
  plant.set_command(WheelSpeeds(5.0, -5.0));
  Advance(&plant, 3.0);
  EXPECT_LE(plant.true_wheel_speeds()[0], p.drive_max_speed_rad_s);
  EXPECT_NEAR(plant.true_wheel_speeds()[0], p.drive_max_speed_rad_s, 1e-6);
  EXPECT_NEAR(plant.true_wheel_speeds()[1], -p.drive_max_speed_rad_s, 1e-6);
  plant.set_command(WheelSpeeds(0.4, 0.4));  // no windup: returns quickly
  Advance(&plant, 2.5);
  EXPECT_NEAR(plant.true_wheel_speeds()[0], 0.4, 5e-3);
  EXPECT_NEAR(plant.true_wheel_speeds()[1], 0.4, 5e-3);
}

TEST(PlantDrive, DeadZone) {
  const double sp = 0.03;  // inside the 0.05 rad/s dead zone
  PlantParams p = NoSlip(Quiet());
  ASSERT_GT(p.drive_dead_zone_rad_s, sp);
  p.vel_kp = 0.0;
  p.vel_ki = 0.0;
  p.dead_zone_compensation_rad_s = 0.0;
  {
    Plant plant(p, Pose(1.0, 2.0, 0.5));
    plant.set_command(WheelSpeeds(sp, sp));
    Advance(&plant, 2.0);
    EXPECT_EQ(plant.true_wheel_speeds()[0], 0.0);
    EXPECT_EQ(plant.true_wheel_speeds()[1], 0.0);
    EXPECT_EQ(plant.true_pose(), Pose(1.0, 2.0, 0.5));
  }
  {  // Exact compensation restores the setpoint.
    p.dead_zone_compensation_rad_s = p.drive_dead_zone_rad_s;
    Plant plant(p, Pose::Zero());
    plant.set_command(WheelSpeeds(sp, sp));
    Advance(&plant, 2.0);
    EXPECT_NEAR(plant.true_wheel_speeds()[0], sp, 1e-6);
    EXPECT_GT(plant.true_pose().x(), 0.01);
  }
  {  // The default robust loop (PI + partial compensation) also tracks inside the dead zone.
    Plant plant(NoSlip(Quiet()), Pose::Zero());
    plant.set_command(WheelSpeeds(sp, sp));
    Advance(&plant, 4.0);
    EXPECT_NEAR(plant.true_wheel_speeds()[0], sp, 1e-3);
  }
}

TEST(PlantKinematics, StraightLineWithoutSlip) {
  PlantParams p = NoSlip(Quiet());
  const Pose x0(1.0, 2.0, 0.3);
  Plant plant(p, x0);
  plant.set_command(WheelSpeeds(0.4, 0.4));
  double dist = 0.0, prev = 0.0;
  for (int k = 0; k < 10000; ++k) {
    plant.step();
    const double w = plant.true_wheel_speeds()[0];
    dist += p.wheel_radius_m * (w + prev) / 2.0 * 1e-3;
    prev = w;
  }
  const Pose x = plant.true_pose();
  const double dx = x.x() - x0.x(), dy = x.y() - x0.y();
  EXPECT_NEAR(x.z(), x0.z(), 1e-12);
  EXPECT_NEAR(-std::sin(x0.z()) * dx + std::cos(x0.z()) * dy, 0.0, 1e-12);  // cross-track
  EXPECT_NEAR(std::cos(x0.z()) * dx + std::sin(x0.z()) * dy, dist, 1e-9);
  EXPECT_NEAR(dist, 0.4 * p.wheel_radius_m * 10.0, 0.1);  // minus the start-up lag
  EXPECT_NEAR(plant.true_rate().x(), std::cos(x0.z()) * 0.4 * p.wheel_radius_m, 1e-4);
}

TEST(PlantKinematics, CircleWithoutSlipMatchesExactArc) {
  PlantParams p = NoSlip(Quiet());
  Plant plant(p, Pose(0.0, 0.0, 0.0));
  const double wr = 0.5, wl = 0.3;
  plant.set_command(WheelSpeeds(wr, wl));
  Advance(&plant, 8.0);  // settle the drives
  const Pose x0 = plant.true_pose();
  const double v = p.wheel_radius_m * (wr + wl) / 2.0;
  const double w = p.wheel_radius_m * (wr - wl) / (2.0 * p.half_track_m);
  const double R = v / w;
  const double cx = x0.x() - R * std::sin(x0.z()), cy = x0.y() + R * std::cos(x0.z());
  double max_err = 0.0;
  for (int k = 1; k <= 30000; ++k) {
    plant.step();
    const double t = k * 1e-3;
    const double a = x0.z() + w * t;
    const Pose exact(cx + R * std::sin(a), cy - R * std::cos(a), a);
    max_err = std::max(max_err, (plant.true_pose() - exact).norm());
  }
  EXPECT_LT(max_err, 1e-4);
  EXPECT_NEAR(plant.true_rate().z(), w, 1e-6);
}

TEST(PlantKinematics, SlipTurnsLessThanCommanded) {
  PlantParams p = Quiet();  // default slip
  ASSERT_GT(p.icr_expansion, 1.0);
  Plant plant(p, Pose::Zero());
  const double wr = 0.5, wl = 0.3;
  plant.set_command(WheelSpeeds(wr, wl));
  Advance(&plant, 8.0);
  const double a0 = plant.true_pose().z();
  Advance(&plant, 10.0);
  const double yaw_rate = (plant.true_pose().z() - a0) / 10.0;
  const double commanded = p.wheel_radius_m * (wr - wl) / (2.0 * p.half_track_m);
  EXPECT_LT(yaw_rate, commanded);
  EXPECT_NEAR(yaw_rate / commanded, (1.0 - p.longitudinal_slip) / p.icr_expansion, 1e-5);
  // Lateral slip: body-frame side velocity = gain * vx * wz.
  const Vec3 r = plant.true_rate();
  const double a = plant.true_pose().z();
  const double vx = std::cos(a) * r.x() + std::sin(a) * r.y();
  const double vy = -std::sin(a) * r.x() + std::cos(a) * r.y();
  EXPECT_NEAR(vx, p.wheel_radius_m * (1.0 - p.longitudinal_slip) * (wr + wl) / 2.0, 1e-6);
  EXPECT_NEAR(vy, p.lateral_slip_gain * vx * r.z(), 1e-9);
  EXPECT_GT(std::abs(vy), 0.0);
}

TEST(PlantSensors, WheelSpeedNoiseStatistics) {
  PlantParams p;  // default noise
  p.seed = 7;
  Plant plant(p, Pose::Zero());
  plant.set_command(WheelSpeeds(0.5, 0.3));
  Advance(&plant, 5.0);
  const int n = 40000;
  double sum[4] = {0, 0, 0, 0}, sq[4] = {0, 0, 0, 0};
  int front_rear_equal = 0;
  for (int k = 0; k < n; ++k) {
    plant.step();
    const WheelSpeeds w = plant.true_wheel_speeds();
    const auto m = plant.measure_wheel_speeds();
    const double truth[4] = {w[1], w[0], w[0], w[1]};  // FL, FR, RR, RL
    for (int i = 0; i < 4; ++i) {
      const double e = m[i] - truth[i];
      sum[i] += e;
      sq[i] += e * e;
    }
    front_rear_equal += (m[1] == m[2]);
  }
  const double s = p.wheel_speed_noise_rad_s;
  for (int i = 0; i < 4; ++i) {
    const double mean = sum[i] / n;
    const double sd = std::sqrt(sq[i] / n - mean * mean);
    EXPECT_NEAR(mean, 0.0, 4.0 * s / std::sqrt(n)) << "wheel " << i;
    EXPECT_NEAR(sd, s, 0.03 * s) << "wheel " << i;
  }
  EXPECT_EQ(front_rear_equal, 0);
}

TEST(PlantSensors, VslamRateLatencyDropoutAndNoise) {
  PlantParams p;
  p.seed = 11;
  p.vslam_dropout_probability = 0.2;
  p.vslam_latency_s = 0.1;
  p.vslam_position_noise_m = 0.02;
  Plant plant(p, Pose(0.0, 0.0, 3.0));
  plant.set_command(WheelSpeeds(0.5, 0.3));
  const int steps = 200000;  // 200 s: 4000 captures
  std::vector<Pose> truth(steps + 1);
  truth[0] = plant.true_pose();
  int fixes = 0;
  double last_capture = -1.0, sx = 0, sxx = 0, sa = 0, saa = 0;
  for (int k = 1; k <= steps; ++k) {
    plant.step();
    truth[k] = plant.true_pose();
    VslamFix f;
    while (plant.poll_vslam(&f)) {
      ++fixes;
      EXPECT_GT(f.capture_time_s, last_capture);
      last_capture = f.capture_time_s;
      EXPECT_NEAR(f.delivery_time_s - f.capture_time_s, p.vslam_latency_s, 1e-12);
      EXPECT_GE(plant.time_s(), f.delivery_time_s - 1e-9);
      EXPECT_LT(plant.time_s() - f.delivery_time_s, 1e-3 + 1e-9);  // polled every cycle
      const double periods = f.capture_time_s * p.vslam_rate_hz;
      EXPECT_NEAR(periods, std::round(periods), 1e-6);
      EXPECT_GT(f.pose.z(), -M_PI);
      EXPECT_LE(f.pose.z(), M_PI);
      const Pose& x = truth[std::lround(f.capture_time_s * 1000.0)];
      const double ex = f.pose.x() - x.x(), ea = wrap_angle(f.pose.z() - x.z());
      sx += ex; sxx += ex * ex; sa += ea; saa += ea * ea;
    }
  }
  const double captures = steps / 1000.0 * p.vslam_rate_hz + 1.0 - p.vslam_latency_s * p.vslam_rate_hz;
  const double expect = captures * (1.0 - p.vslam_dropout_probability);
  const double sigma = std::sqrt(captures * p.vslam_dropout_probability * (1 - p.vslam_dropout_probability));
  EXPECT_NEAR(fixes, expect, 4.0 * sigma);
  EXPECT_NEAR(sx / fixes, 0.0, 4.0 * p.vslam_position_noise_m / std::sqrt(fixes));
  EXPECT_NEAR(std::sqrt(sxx / fixes), p.vslam_position_noise_m, 0.1 * p.vslam_position_noise_m);
  EXPECT_NEAR(std::sqrt(saa / fixes), p.vslam_heading_noise_rad, 0.1 * p.vslam_heading_noise_rad);
}

TEST(PlantSensors, NoDropoutGivesEveryFixAtTheConfiguredRate) {
  PlantParams p = Quiet();
  p.vslam_rate_hz = 25.0;
  p.vslam_latency_s = 0.0;
  Plant plant(p, Pose::Zero());
  int fixes = 0;
  VslamFix f;
  while (plant.poll_vslam(&f)) ++fixes;  // the t = 0 capture, no latency
  EXPECT_EQ(fixes, 1);
  for (int k = 0; k < 10000; ++k) {
    plant.step();
    while (plant.poll_vslam(&f)) {
      ++fixes;
      EXPECT_EQ(f.delivery_time_s, plant.time_s());
    }
  }
  EXPECT_EQ(fixes, 251);
}

TEST(Plant, DeterministicForASeed) {
  auto run = [](uint64_t seed, std::vector<double>* out) {
    PlantParams p;
    p.seed = seed;
    Plant plant(p, Pose::Zero());
    for (int k = 0; k < 5000; ++k) {
      plant.set_command(WheelSpeeds(0.4 + 0.1 * std::sin(k * 1e-3), 0.3));
      plant.step();
      const auto m = plant.measure_wheel_speeds();
      out->insert(out->end(), m.begin(), m.end());
      VslamFix f;
      while (plant.poll_vslam(&f)) {
        out->push_back(f.capture_time_s);
        out->insert(out->end(), f.pose.data(), f.pose.data() + 3);
      }
    }
    out->insert(out->end(), plant.true_pose().data(), plant.true_pose().data() + 3);
  };
  std::vector<double> a, b, c;
  run(3, &a);
  run(3, &b);
  run(4, &c);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(Plant, VslamStreamIndependentOfWheelReads) {
  auto fixes = [](int read_every) {
    PlantParams p;
    p.seed = 9;
    Plant plant(p, Pose::Zero());
    plant.set_command(WheelSpeeds(0.5, 0.3));
    std::vector<double> out;
    for (int k = 1; k <= 3000; ++k) {
      plant.step();
      if (k % read_every == 0) plant.measure_wheel_speeds();
      VslamFix f;
      while (plant.poll_vslam(&f)) out.insert(out.end(), f.pose.data(), f.pose.data() + 3);
    }
    return out;
  };
  const std::vector<double> a = fixes(1), b = fixes(7);
  EXPECT_GT(a.size(), 100u);
  EXPECT_EQ(a, b);
}

TEST(Plant, NonFiniteCommandStops) {
  Plant plant(Quiet(), Pose::Zero());
  plant.set_command(WheelSpeeds(std::nan(""), 0.3));
  Advance(&plant, 3.0);
  EXPECT_TRUE(plant.true_pose().allFinite());
  EXPECT_NEAR(plant.true_wheel_speeds()[0], 0.0, 1e-3);
  EXPECT_NEAR(plant.true_wheel_speeds()[1], 0.3, 1e-3);
}

}  // namespace
}  // namespace skid
