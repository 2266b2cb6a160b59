// The estimator on the simulated platform (slip, noisy wheels, VSLAM latency and dropouts):
// the latency-compensated estimate against the raw newest fix, both against ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "skid/estimator.hpp"
#include "skid/plant.hpp"

namespace skid {
namespace {

struct Errors { double comp_rms_m, raw_rms_m, comp_max_m, heading_max_rad; };

// Exact VSLAM poses: the filter is told they are ~exact (1 mm, 0.3 mrad: the odometry's own
// error over a fix period must still pass the gate).
EstimatorParams ExactFixes() {
  EstimatorParams ep;
  ep.position_noise_m = 1e-3;
  ep.heading_noise_rad = 3e-4;
  return ep;
}

Errors RunOnPlant(double latency_s, uint64_t seed, bool vslam_noise,
                  const EstimatorParams& ep = EstimatorParams()) {
  PlantParams pp;  // default slip, wheel noise and dropouts
  pp.vslam_latency_s = latency_s;
  if (!vslam_noise) {
    pp.vslam_position_noise_m = 0.0;
    pp.vslam_heading_noise_rad = 0.0;
  }
  pp.seed = seed;
  Plant plant(pp, Pose(0.0, 0.0, 2.5));
  Estimator est{PlatformParams(), ep};
  Pose raw = Pose::Zero();
  double se_comp = 0, se_raw = 0, max_comp = 0, max_head = 0;
  long n = 0;
  for (int k = 0; k < 40000; ++k) {  // 40 s
    const double t = plant.time_s();
    // A curving command inside the controller's bounds [0.1, 0.8] rad/s.
    plant.set_command(WheelSpeeds(0.5 + 0.25 * std::sin(0.5 * t), 0.35 - 0.2 * std::sin(0.3 * t)));
    plant.step();
    const auto m = plant.measure_wheel_speeds();  // FL, FR, RR, RL
    est.add_wheel_speeds(plant.time_s(), WheelSpeeds(0.5 * (m[1] + m[2]), 0.5 * (m[0] + m[3])));
    VslamFix f;
    while (plant.poll_vslam(&f)) {
      EXPECT_TRUE(est.add_pose(f.capture_time_s, f.pose));
      raw = f.pose;
    }
    if (plant.time_s() < 2.0) continue;
    const Pose& x = plant.true_pose();
    const Pose e = est.estimate(plant.time_s());
    const double ec = (e.head<2>() - x.head<2>()).norm();
    const double er = (raw.head<2>() - x.head<2>()).norm();
    se_comp += ec * ec;
    se_raw += er * er;
    max_comp = std::max(max_comp, ec);
    max_head = std::max(max_head, std::abs(e.z() - x.z()));  // both unwrapped
    ++n;
  }
  EXPECT_GT(std::abs(plant.true_pose().z() - 2.5), 1.0);  // it did turn (across pi)
  return Errors{std::sqrt(se_comp / n), std::sqrt(se_raw / n), max_comp, max_head};
}

TEST(EstimatorOnPlant, CompensationRemovesTheLatencyError) {
  // Exact VSLAM poses: what is left is the odometry error from slip and wheel noise.
  for (double latency_s : {0.06, 0.1, 0.2}) {
    const Errors e = RunOnPlant(latency_s, 5, false, ExactFixes());
    std::printf("exact fixes, latency %3.0f ms: RMS compensated %.2f mm, raw %.2f mm (ratio %.3f), "
                "max compensated %.2f mm, max heading err %.4f rad\n",
                latency_s * 1e3, e.comp_rms_m * 1e3, e.raw_rms_m * 1e3,
                e.comp_rms_m / e.raw_rms_m, e.comp_max_m * 1e3, e.heading_max_rad);
    // Measured: ratio 0.010-0.011, max heading error 2.3-4.4 mrad over the three latencies;
    // bounds 2x and 1.6x.
    EXPECT_LT(e.comp_rms_m, 0.02 * e.raw_rms_m) << "latency " << latency_s;
    EXPECT_LT(e.heading_max_rad, 0.007) << "latency " << latency_s;
  }
}

TEST(EstimatorOnPlant, WithNoisyFixesTheErrorIsAtTheNoiseFloor) {
  const PlantParams defaults;
  const double floor_m = std::sqrt(2.0) * defaults.vslam_position_noise_m;  // 2-D RMS of a fix
  const Errors e = RunOnPlant(0.1, 6, true);
  std::printf("noisy fixes, latency 100 ms: RMS compensated %.2f mm (fix noise %.2f mm), "
              "raw %.2f mm\n", e.comp_rms_m * 1e3, floor_m * 1e3, e.raw_rms_m * 1e3);
  EXPECT_LT(e.comp_rms_m, 1.15 * floor_m);
  EXPECT_LT(e.comp_rms_m, 0.6 * e.raw_rms_m);
  EXPECT_LT(e.heading_max_rad, 0.05);
}

TEST(EstimatorOnPlant, TheNoiseModelFiltersTheFixNoise) {
  // The same noisy fixes, the filter told they are nearly exact (it then follows each fix, as
  // the paper's scheme) against the plant's documented VSLAM noise (the defaults).
  EstimatorParams trusting = ExactFixes();
  trusting.gate_chi2 = 1e12;  // no gating: 1 mm is far below the real 10 mm
  const Errors full = RunOnPlant(0.1, 6, true, trusting);
  const Errors low = RunOnPlant(0.1, 6, true);
  std::printf("noisy fixes, latency 100 ms: RMS %.2f mm following each fix, %.2f mm filtered "
              "(max %.2f vs %.2f mm)\n", full.comp_rms_m * 1e3, low.comp_rms_m * 1e3,
              full.comp_max_m * 1e3, low.comp_max_m * 1e3);
  EXPECT_LT(low.comp_rms_m, 0.6 * full.comp_rms_m);
  EXPECT_LT(low.comp_max_m, full.comp_max_m);
  EXPECT_LT(low.heading_max_rad, 0.02);
}

}  // namespace
}  // namespace skid
