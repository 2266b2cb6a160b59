// The random-plant suite (docs/plants.md): 20 plants drawn with seed 1 from the documented
// distribution, each on the circle, the lemniscate and a file trajectory (config/trajectories/
// bump.csv), with today's estimator and the default controller (rti); the plants that cannot
// drive a reference forward only also bidirectional. One ctest entry per trajectory and block of
// 5 plants, so that ctest -j runs them side by side.
// Shortened runs (circle 60 s, lemniscate 90 s, bump.csv whole, 68 s), starts from rest included.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "daemon_core/closed_loop.hpp"
#include "support/closed_loop_safety.hpp"
#include "skid/reference.hpp"
#include "skid/config.hpp"
#include "skid/plant.hpp"

namespace {

constexpr uint64_t kSeed = 1;
constexpr int kPlants = 20, kBlock = 5;

// Tracking bounds of one run: position RMS, max, |mean along-track error| [m], velocity RMS.
struct Bounds {
  double rms_m, max_m, along_m, vel_rms_mps;
};

struct Case {
  const char* label;
  const char* trajectory;  // built-in name or a path under SKID_SOURCE_DIR
  bool file;
  double duration_s;
  // The drivable plants forward only; then the undrivable ones (the reference needs wheel speeds
  // outside the bounds with their true slip): forward only the largest position error, and
  // bidirectional, where they drive it, the bounds of a drivable plant.
  Bounds drivable;
  double undrivable_max_m;
  Bounds bidirectional;
};

// Position RMS and |mean along-track error| are held to the goal (docs/plants.md: 1.0 cm and
// 0.3 cm for every plant it can drive) where the measured worst is below it by a margin; every
// other bound is the measured worst times 1.3, for the floating-point differences between builds
// (other compilers, sanitizers) that move a closed loop a little. Measured worst (this test's
// output, creep start, EKF with slip adaptation and the fix noise learnt, RMS / max / |along|
// [cm], velocity RMS [mm/s]):
// - circle, 20 drivable: 0.67 / 2.25 / 0.18 / 5.44;
// - lemniscate, 8 drivable: 0.78 / 3.27 / 0.09 / 6.27; 12 undrivable forward only: max 9.27;
//   the 12 bidirectional: 0.61 / 1.40 / 0.10 / 3.91;
// - bump.csv, 20 drivable: 0.75 / 3.95 / 0.30 / 6.39 before the wheel floor (docs/velocity.md);
//   with it, commit 1bd535b: 0.64 / 2.31 / 0.24 (plant 19, whose stop at the end lagged) / 4.39,
//   so its along-track bound is now the goal.
// Circle and bump.csv have no undrivable plant: their undrivable and bidirectional bounds are
// those of the drivable ones (not exercised).
const Case kCases[] = {
    {"circle", "circle", false, 60.0, {0.010, 0.0293, 0.003, 0.0071}, 0.0293,
     {0.010, 0.0293, 0.003, 0.0071}},
    {"lemniscate", "lemniscate", false, 90.0, {0.010, 0.0425, 0.003, 0.0082}, 0.121,
     {0.010, 0.0182, 0.003, 0.0051}},
    {"bumpfile", "config/trajectories/bump.csv", true, 0.0, {0.010, 0.0514, 0.003, 0.0083},
     0.0514, {0.010, 0.0514, 0.003, 0.0083}},
};

// A violation of the check larger than this counts as undrivable. Smaller ones are drivable to
// within millimetres: the creep speed is set with the nominal model, so with a plant's ICR
// expansion the inner wheel at creep is a few mrad/s below u_min (0.001-0.009 rad/s measured).
constexpr double kUndrivableRadS = 0.01;

// The largest speed excess of the reference over the wheel bounds through the controller's
// model with the plant's true slip (0: drivable).
double true_slip_excess(const skid::AppConfig& cfg, const skid::Trajectory& traj) {
  const skid::PlantParams& p = cfg.plant;
  skid::ModelSlip slip;
  slip.radius_scale = p.wheel_radius_m * (1.0 - p.longitudinal_slip) / cfg.platform.wheel_radius_m;
  slip.icr_expansion = p.icr_expansion * p.half_track_m / cfg.platform.half_track_m;
  slip.lateral_slip_gain = p.lateral_slip_gain;
  skid::Model model(cfg.platform);
  model.set_slip(slip);
  return skid::check_feasibility(traj, model, cfg.ocp).max_speed_excess_rad_s;
}

// The hazards, whatever the plant: every command finite, inside the wheel bounds and the rate
// bound, no solve given up on.
void expect_tracks(const skid::ClosedLoopResult& r, const Bounds& b, int k) {
  EXPECT_LE(r.position_error_m.rms(), b.rms_m) << k;
  EXPECT_LE(r.position_error_m.max(), b.max_m) << k;
  EXPECT_LE(std::abs(r.mean_along_track_error_m()), b.along_m) << k;
  EXPECT_LE(r.velocity_error_mps.rms(), b.vel_rms_mps) << k;
}

void print_run(int k, const char* label, const char* drive, const skid::ClosedLoopResult& r,
               double excess) {
  std::printf("plant %2d %s %s: pos avg %.2f rms %.2f max %.2f cm, along %.2f cm, vel rms %.2f "
              "mm/s; true-slip excess %.3f rad/s, reported in %.1f %% of cycles\n",
              k, label, drive, 100 * r.position_error_m.avg(), 100 * r.position_error_m.rms(),
              100 * r.position_error_m.max(), 100 * r.mean_along_track_error_m(),
              1000 * r.velocity_error_mps.rms(), excess,
              r.cycles ? 100.0 * r.ff_outside_cycles / r.cycles : 0.0);
}

class RandomPlants : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(RandomPlants, TrackWithinTheMeasuredBoundsAndSafely) {
  const Case& c = kCases[std::get<0>(GetParam())];
  const int first = std::get<1>(GetParam()) * kBlock;
  skid::AppConfig cfg;
  cfg.solver.backend = skid::SolverBackend::kRti;
  cfg.sim.duration_s = c.duration_s;
  cfg.trajectory.name =
      c.file ? std::string(SKID_SOURCE_DIR) + "/" + c.trajectory : std::string(c.trajectory);
  // The same configuration driving both ways (docs/drive_direction.md), with its own reference:
  // the ends are not retimed to a creep speed there.
  skid::AppConfig bidir = cfg;
  bidir.ocp.direction = skid::DriveDirection::kBidirectional;
  std::string error;
  skid::ReferencePrep prep;  // the reference as the daemon runs it (ends retimed)
  auto traj = skid::make_reference(cfg.platform, cfg.ocp, cfg.trajectory, &prep, &error);
  ASSERT_TRUE(traj) << error;
  auto traj_bidir = skid::make_reference(bidir.platform, bidir.ocp, bidir.trajectory, &prep, &error);
  ASSERT_TRUE(traj_bidir) << error;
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
    print_run(k, c.label, "forward_only", r, excess);
    skid::expect_safe(r, cfg.ocp, "plant " + std::to_string(k) + ": ");
    EXPECT_EQ(r.fallbacks, 0) << k;
    if (excess <= kUndrivableRadS) {
      expect_tracks(r, c.drivable, k);
      continue;
    }
    // Not silently tracked badly: the controller, with the slip it estimated, reports the
    // window it cannot drive; and the platform stays near the path.
    EXPECT_GT(r.ff_outside_cycles, 0) << k;
    EXPECT_LE(r.position_error_m.max(), c.undrivable_max_m) << k;
    // What such a user configures: drive.direction bidirectional, where the inner wheel may
    // go below u_min and reverse. There the plant drives the reference, and is held to the
    // bounds of a drivable one.
    bidir.plant = cfg.plant;
    const double bidir_excess = true_slip_excess(bidir, *traj_bidir);
    EXPECT_LE(bidir_excess, kUndrivableRadS) << k;
    const skid::ClosedLoopResult rb = skid::run_closed_loop(bidir, *traj_bidir, nullptr);
    ASSERT_TRUE(rb.error.empty()) << rb.error;
    print_run(k, c.label, "bidirectional", rb, bidir_excess);
    skid::expect_safe(rb, bidir.ocp, "plant " + std::to_string(k) + " bidirectional: ");
    EXPECT_EQ(rb.fallbacks, 0) << k;
    expect_tracks(rb, c.bidirectional, k);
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
