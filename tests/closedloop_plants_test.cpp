// The random-plant suite (docs/plants.md): 20 plants drawn with seed 1 from the documented
// distribution, each on the circle, the lemniscate and a file trajectory (config/trajectories/
// bump.csv), with today's estimator and the default controller (rti). One ctest entry per
// trajectory and block of 5 plants, so that ctest -j runs them side by side.
// Shortened runs (circle 60 s, lemniscate 90 s, bump.csv whole, 68 s), starts from rest included.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "skid/feasibility.hpp"
#include "skid/config.hpp"
#include "skid/plant.hpp"
#include "skid/sim.hpp"

namespace {

constexpr uint64_t kSeed = 1;
constexpr int kPlants = 20, kBlock = 5;

struct Case {
  const char* label;
  const char* trajectory;  // built-in name or a path under SKID_SOURCE_DIR
  bool file;
  double duration_s;
  // Bounds over the drivable plants: the worst of the 20 measured (this test's output, creep
  // start, EKF with adaptation, the default estimator noise) times 1.3, for the floating-point
  // differences between builds (other compilers, sanitizers) that move a closed loop a little.
  // Measured worst (RMS / max / |along| [cm], velocity RMS [mm/s]): circle 1.03 / 2.85 / 0.47 /
  // 6.53 (20 drivable); lemniscate 1.29 / 3.31 / 0.20 / 7.18 (8 drivable); bump.csv 1.06 / 3.93 /
  // 0.38 / 7.64 (20 drivable).
  double rms_m, max_m, along_m, vel_rms_mps;
  // Undrivable plants (the reference needs wheel speeds outside the bounds with their slip):
  // the largest position error, the worst measured times 1.3 (lemniscate: 9.41 cm, plant 12 of
  // 12 undrivable; none on the circle and bump.csv, where it is the drivable plants' maximum).
  double undrivable_max_m;
};

const Case kCases[] = {
    {"circle", "circle", false, 60.0, 0.0134, 0.0371, 0.0061, 0.0085, 0.0371},
    {"lemniscate", "lemniscate", false, 90.0, 0.0168, 0.0430, 0.0026, 0.0093, 0.122},
    {"bumpfile", "config/trajectories/bump.csv", true, 0.0, 0.0138, 0.0511, 0.0049, 0.0099, 0.0511},
};

// A violation of the check larger than this counts as undrivable. Smaller ones are drivable to
// within millimetres: the creep speed is set with the nominal model, so with a plant's ICR
// expansion the inner wheel at creep is a few mrad/s below u_min (0.001-0.009 rad/s measured).
constexpr double kUndrivableRadS = 0.01;

// The largest speed excess of the reference over the wheel bounds through the controller's
// model with the plant's true slip (0: drivable).
double true_slip_excess(const skid::SkidConfig& cfg, const skid::Trajectory& traj) {
  const skid::PlantParams& p = cfg.plant;
  skid::ModelSlip slip;
  slip.radius_scale = p.wheel_radius_m * (1.0 - p.longitudinal_slip) / cfg.platform.wheel_radius_m;
  slip.icr_expansion = p.icr_expansion * p.half_track_m / cfg.platform.half_track_m;
  slip.lateral_slip_gain = p.lateral_slip_gain;
  skid::Model model(cfg.platform);
  model.set_slip(slip);
  return skid::check_feasibility(traj, model, cfg.ocp).max_speed_excess_rad_s;
}

class RandomPlants : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(RandomPlants, TrackWithinTheMeasuredBoundsAndSafely) {
  const Case& c = kCases[std::get<0>(GetParam())];
  const int first = std::get<1>(GetParam()) * kBlock;
  skid::SkidConfig cfg;
  cfg.solver.backend = skid::SolverBackend::kRti;
  cfg.sim.duration_s = c.duration_s;
  cfg.trajectory.name =
      c.file ? std::string(SKID_SOURCE_DIR) + "/" + c.trajectory : std::string(c.trajectory);
  std::string error;
  skid::ReferencePrep prep;  // the reference as the daemon runs it (ends retimed)
  auto traj = skid::make_reference(cfg.platform, cfg.ocp, cfg.trajectory, &prep, &error);
  ASSERT_TRUE(traj) << error;
  const skid::PlantParams nominal = cfg.plant;
  for (int k = first; k < first + kBlock; ++k) {
    cfg.plant = skid::random_plant(nominal, kSeed, k);
    ASSERT_TRUE(skid::validate(cfg, &error)) << "plant " << k << ": " << error;
    // Can this plant drive the reference at all? The load-time check with the plant's true
    // slip through the controller's model (docs/plants.md, "Undrivable plants"): a turn whose
    // inner wheel would need less than u_min / u_max of the outer one at this ICR expansion is
    // not drivable forward only at any speed. Independent of the estimator.
    const double excess = true_slip_excess(cfg, *traj);
    const skid::ClosedLoopResult r = skid::run_closed_loop(cfg, *traj, nullptr);
    ASSERT_TRUE(r.error.empty()) << r.error;
    std::printf("plant %2d %s: pos avg %.2f rms %.2f max %.2f cm, along %.2f cm, vel rms %.2f "
                "mm/s; true-slip excess %.3f rad/s, reported in %.1f %% of cycles\n",
                k, c.label, 100 * r.position_error_m.avg(), 100 * r.position_error_m.rms(),
                100 * r.position_error_m.max(), 100 * r.mean_along_track_error_m(),
                1000 * r.velocity_error_mps.rms(), excess,
                r.cycles ? 100.0 * r.ff_outside_cycles / r.cycles : 0.0);
    // The hazards first: every command finite, inside the wheel bounds and the rate bound, no
    // solve given up on, whatever the plant.
    EXPECT_EQ(r.non_finite, 0) << k;
    EXPECT_EQ(r.commands_out_of_bounds, 0) << k;
    EXPECT_EQ(r.fallbacks, 0) << k;
    EXPECT_LE(r.max_command_rate_rad_s2, cfg.ocp.du_max.maxCoeff() + 1e-6) << k;
    if (excess > kUndrivableRadS) {
      // Not silently tracked badly: the controller, with the slip it estimated, reports the
      // window it cannot drive; and the platform stays near the path.
      EXPECT_GT(r.ff_outside_cycles, 0) << k;
      EXPECT_LE(r.position_error_m.max(), c.undrivable_max_m) << k;
      continue;
    }
    EXPECT_LE(r.position_error_m.rms(), c.rms_m) << k;
    EXPECT_LE(r.position_error_m.max(), c.max_m) << k;
    EXPECT_LE(std::abs(r.mean_along_track_error_m()), c.along_m) << k;
    EXPECT_LE(r.velocity_error_mps.rms(), c.vel_rms_mps) << k;
  }
}

INSTANTIATE_TEST_SUITE_P(Seed1, RandomPlants,
                         ::testing::Combine(::testing::Range(0, 3),
                                            ::testing::Range(0, kPlants / kBlock)),
                         [](const auto& info) {
                           const int b = std::get<1>(info.param);
                           return std::string(kCases[std::get<0>(info.param)].label) + "_plants" +
                                  std::to_string(b * kBlock) + "to" +
                                  std::to_string(b * kBlock + kBlock - 1);
                         });

}  // namespace
