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
  trusting.adapt_fix_noise = false;  // and it keeps trusting them (else it learns the 10 mm)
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

namespace skid {
namespace {

// One plant cycle on a curving command inside the controller's bounds, its wheel speeds and
// fixes given to the estimator.
void StepCurving(Plant* plant, Estimator* est) {
  const double t = plant->time_s();
  plant->set_command(WheelSpeeds(0.5 + 0.25 * std::sin(0.5 * t), 0.35 - 0.2 * std::sin(0.3 * t)));
  plant->step();
  const auto m = plant->measure_wheel_speeds();
  est->add_wheel_speeds(plant->time_s(), WheelSpeeds(0.5 * (m[1] + m[2]), 0.5 * (m[0] + m[3])));
  VslamFix f;
  while (plant->poll_vslam(&f)) est->add_pose(f.capture_time_s, f.pose);
}

struct Adapted {
  ModelSlip filter, model;
  double max_step[3] = {0, 0, 0};  // largest change of model_slip() between wheel samples
};

// The mismatched plant of docs/estimation.md (wheel radius -4 %, ICR expansion 1.5, lateral slip
// 0.15, the default 1 % longitudinal slip) driven along a curving path for 90 s.
Adapted AdaptOnMismatchedPlant(bool adapt, uint64_t seed) {
  PlantParams pp;
  pp.wheel_radius_m = 0.48;
  pp.icr_expansion = 1.5;
  pp.lateral_slip_gain = 0.15;
  pp.seed = seed;
  Plant plant(pp, Pose(0.0, 0.0, 0.3));
  EstimatorParams ep;
  ep.adapt = adapt;
  Estimator est{PlatformParams(), ep};
  Adapted a;
  ModelSlip prev = est.model_slip();
  for (int k = 0; k < 90000; ++k) {
    StepCurving(&plant, &est);
    const ModelSlip s = est.model_slip();
    a.max_step[0] = std::max(a.max_step[0], std::abs(s.radius_scale - prev.radius_scale));
    a.max_step[1] = std::max(a.max_step[1], std::abs(s.icr_expansion - prev.icr_expansion));
    a.max_step[2] = std::max(a.max_step[2], std::abs(s.lateral_slip_gain - prev.lateral_slip_gain));
    prev = s;
  }
  a.filter = est.filter_slip();
  a.model = est.model_slip();
  return a;
}

TEST(EstimatorOnPlant, AdaptationRecoversTheSlipOfAMismatchedPlant) {
  const double sv_true = 0.48 / 0.5 * (1.0 - PlantParams().longitudinal_slip);  // 0.9504
  for (uint64_t seed : {1, 2, 3}) {
    const Adapted a = AdaptOnMismatchedPlant(true, seed);
    std::printf("seed %d: radius scale %.4f (true %.4f), ICR expansion %.3f (1.5), lateral slip "
                "%.3f (0.15); model %.4f %.3f %.3f\n", static_cast<int>(seed),
                a.filter.radius_scale, sv_true, a.filter.icr_expansion,
                a.filter.lateral_slip_gain, a.model.radius_scale, a.model.icr_expansion,
                a.model.lateral_slip_gain);
    // Tolerances (docs/estimation.md) from the worst error over seeds 1-3: radius scale 0.0012
    // (bound 2.5x), ICR expansion 0.003 (3x), lateral slip 0.040 (1.5x: on this path of varying
    // speeds it is the weakly identifiable one; a steady turn pins it better).
    EXPECT_NEAR(a.model.radius_scale, sv_true, 0.003) << seed;
    EXPECT_NEAR(a.model.icr_expansion, 1.5, 0.01) << seed;
    EXPECT_NEAR(a.model.lateral_slip_gain, 0.15, 0.06) << seed;
    // Rate-limited at 1 kHz (one sample = 1 ms).
    EXPECT_LE(a.max_step[0], SlipLimits::kRadiusScaleRatePerS * 1e-3 * (1 + 1e-9));
    EXPECT_LE(a.max_step[1], SlipLimits::kIcrRatePerS * 1e-3 * (1 + 1e-9));
    EXPECT_LE(a.max_step[2], SlipLimits::kLateralRatePerS * 1e-3 * (1 + 1e-9));
  }
}

// Each slip state the filter keeps bounded (SlipLimits, docs/estimation.md) on a plant beyond
// one of its bounds: every estimate it reports (the state, filter_slip(), model_slip()) stays
// inside every bound at every wheel sample, and the pushed one reaches its bound (the plant is
// beyond it, the clamp holds it there). The ICR expansion's lower bound 0.8 is below any plant
// (PlantParams: >= 1), so no plant pushes it.
TEST(EstimatorOnPlant, EveryEstimateStaysInsideItsBoundsOnPlantsBeyondThem) {
  struct Bound { const char* name; int state; double lo, hi; double ModelSlip::*field; };
  const Bound bounds[] = {
      {"radius scale", 3, SlipLimits::kRadiusScaleMin, SlipLimits::kRadiusScaleMax, &ModelSlip::radius_scale},
      {"ICR expansion", 4, SlipLimits::kIcrMin, SlipLimits::kIcrMax, &ModelSlip::icr_expansion},
      {"lateral slip", 5, SlipLimits::kLateralMin, SlipLimits::kLateralMax, &ModelSlip::lateral_slip_gain},
  };
  struct Case { const char* name; int pushed; bool upper; void (*beyond)(PlantParams*); };
  const Case cases[] = {
      {"wheel radius 0.625 m", 0, true, [](PlantParams* p) { p->wheel_radius_m = 0.625; }},  // sv 1.24
      {"wheel radius 0.375 m", 0, false, [](PlantParams* p) { p->wheel_radius_m = 0.375; }},  // sv 0.74
      {"ICR expansion 3.0", 1, true, [](PlantParams* p) { p->icr_expansion = 3.0; }},
      {"lateral slip 0.6", 2, true, [](PlantParams* p) { p->lateral_slip_gain = 0.6; }},
      {"lateral slip -0.3", 2, false, [](PlantParams* p) { p->lateral_slip_gain = -0.3; }},
  };
  for (const Case& c : cases) {
    PlantParams pp;
    c.beyond(&pp);
    Plant plant(pp, Pose(0.0, 0.0, 0.3));
    Estimator est{PlatformParams(), EstimatorParams()};
    double closest = 1e9;  // of the pushed estimate (state) to its bound, over the run
    long outside = 0;
    for (int k = 0; k < 60000; ++k) {  // 60 s
      StepCurving(&plant, &est);
      const ModelSlip filter = est.filter_slip(), model = est.model_slip();
      for (const Bound& b : bounds) {
        for (const double v : {est.state()[b.state], filter.*b.field, model.*b.field}) {
          if (!(v >= b.lo && v <= b.hi)) {
            if (outside++ < 5) ADD_FAILURE() << c.name << ": " << b.name << " " << v << " outside ["
                                             << b.lo << ", " << b.hi << "] at " << plant.time_s() << " s";
          }
        }
      }
      const Bound& p = bounds[c.pushed];
      closest = std::min(closest, std::abs(est.state()[p.state] - (c.upper ? p.hi : p.lo)));
    }
    std::printf("[measured] %s: %s estimate within %.2e of its bound; %ld samples outside\n",
                c.name, bounds[c.pushed].name, closest, outside);
    EXPECT_EQ(outside, 0) << c.name;
    EXPECT_LT(closest, 1e-9) << c.name << ": the plant does not push the estimate to its bound";
  }
}

TEST(EstimatorOnPlant, AdaptOffKeepsTheNominalModel) {
  const Adapted a = AdaptOnMismatchedPlant(false, 1);
  EXPECT_EQ(a.model, ModelSlip());
  EXPECT_EQ(a.filter, ModelSlip());
}

}  // namespace
}  // namespace skid

namespace skid {
namespace {

struct NoiseRun {
  double rms_m = 0.0;  // compensated position error after the first 10 s
  Eigen::Vector2d fix_noise = Eigen::Vector2d::Zero();  // in use at the end [m, rad]
  long used = 0, rejected = 0;
};

// 60 s on the curving command (StepCurving) with the given plant and estimator.
NoiseRun RunNoisy(const PlantParams& pp, const EstimatorParams& ep) {
  Plant plant(pp, Pose(0.0, 0.0, 0.3));
  Estimator est{PlatformParams(), ep};
  NoiseRun r;
  double se = 0.0;
  long n = 0;
  for (int k = 0; k < 60000; ++k) {
    StepCurving(&plant, &est);
    if (plant.time_s() < 10.0) continue;
    se += (est.estimate(plant.time_s()).head<2>() - plant.true_pose().head<2>()).squaredNorm();
    ++n;
  }
  r.rms_m = std::sqrt(se / n);
  r.fix_noise = est.fix_noise_std();
  r.used = est.fixes_used();
  r.rejected = est.fixes_rejected();
  return r;
}

// A VSLAM three times noisier than configured (the random plants' 3 cm against the 1 cm
// default): the filter learns the noise, stops gating good fixes and filters as well as one told
// the noise.
TEST(EstimatorFixNoise, LearnsTheNoiseOfANoisierVslam) {
  PlantParams pp;
  pp.vslam_position_noise_m = 0.03;
  pp.vslam_latency_s = 0.1;
  EstimatorParams fixed;  // the 1 cm default, not learnt
  fixed.adapt_fix_noise = false;
  EstimatorParams told = fixed;
  told.position_noise_m = 0.03;
  for (uint64_t seed : {1, 2, 3}) {
    pp.seed = seed;
    const NoiseRun learnt = RunNoisy(pp, EstimatorParams());
    const NoiseRun f = RunNoisy(pp, fixed), t = RunNoisy(pp, told);
    std::printf("seed %d, 3 cm fixes: learnt %.2f cm / %.2f mrad, RMS %.2f mm, rejected %ld of "
                "%ld; fixed 1 cm: RMS %.2f mm, rejected %ld; told 3 cm: RMS %.2f mm\n",
                static_cast<int>(seed), 100 * learnt.fix_noise[0], 1e3 * learnt.fix_noise[1],
                1e3 * learnt.rms_m, learnt.rejected, learnt.used + learnt.rejected, 1e3 * f.rms_m,
                f.rejected, 1e3 * t.rms_m);
    // Measured, seeds 1-3: learnt 2.85-3.08 cm, 10-15 of ~1170 fixes rejected (fixed 1 cm:
    // 493-519), RMS 0.97-1.05 times the told filter's, about half the fixed one's. Bounds: the
    // learnt noise within 5 mm (3x), 40 rejections, 1.2 times the told RMS.
    EXPECT_NEAR(learnt.fix_noise[0], 0.03, 0.005) << seed;
    EXPECT_EQ(learnt.fix_noise[1], EstimatorParams().heading_noise_rad) << seed;  // as configured
    EXPECT_LT(learnt.rejected, 40) << seed;
    EXPECT_LT(learnt.rms_m, 1.2 * t.rms_m) << seed;
    EXPECT_LT(learnt.rms_m, f.rms_m) << seed;
  }
}

// The fix noise is measured from fix to fix, so a wrong odometry model (the mismatched plant,
// adaptation off: radius 5 % and ICR expansion 50 % off) is not taken for noise: the noise in
// use stays at the configured VSLAM noise instead of growing with the drift.
TEST(EstimatorFixNoise, AWrongOdometryModelIsNotTakenForFixNoise) {
  PlantParams pp;
  pp.wheel_radius_m = 0.48;
  pp.icr_expansion = 1.5;
  pp.lateral_slip_gain = 0.15;
  EstimatorParams ep;
  ep.adapt = false;
  for (uint64_t seed : {1, 2, 3}) {
    pp.seed = seed;
    const NoiseRun r = RunNoisy(pp, ep);
    std::printf("seed %d, adapt off on the mismatched plant: fix noise %.2f cm / %.2f mrad\n",
                static_cast<int>(seed), 100 * r.fix_noise[0], 1e3 * r.fix_noise[1]);
    EXPECT_EQ(r.fix_noise[0], ep.position_noise_m) << seed;
    // Measured: 1.00 cm / 3.00 mrad (the floor) on seeds 1-3. The heading sees the yaw-rate error
    // of one fix period (up to ~2.6 mrad here against 4.2 of two fixes' noise): at most 1.3x.
    EXPECT_LE(r.fix_noise[1], 1.3 * ep.heading_noise_rad) << seed;
  }
}

}  // namespace
}  // namespace skid
