// Offset-free tracking on a mismatched plant (docs/estimation.md): wheel radius -4 %, ICR
// expansion 1.5, lateral slip 0.15, drive lag 0.3 s and dirtier VSLAM. With the slip adapted the
// steady bias goes; with adaptation off it stays. Simulated time, deterministic for the seed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "daemon_core/closed_loop.hpp"
#include "support/closed_loop_safety.hpp"
#include "skid/reference.hpp"
#include "skid/config.hpp"
#include "support/csv_fields.hpp"

namespace {

struct Tracking {
  double rms_m = 0, avg_m = 0, along_mean_m = 0, cross_mean_m = 0;
  skid::ModelSlip slip;
};

// Error statistics after the start transient (t >= 10 s), from the per-cycle log: position
// error, and its mean along-track and cross-track parts in the reference's frame.
Tracking run_mismatched(bool adapt, double duration_s) {
  skid::AppConfig cfg;
  cfg.solver.backend = skid::SolverBackend::kRti;
  cfg.sim.duration_s = duration_s;
  cfg.plant.wheel_radius_m = 0.48;
  cfg.plant.icr_expansion = 1.5;
  cfg.plant.lateral_slip_gain = 0.15;
  cfg.plant.drive_time_constant_s = 0.3;
  cfg.plant.vslam_position_noise_m = 0.02;
  cfg.plant.vslam_heading_noise_rad = 0.006;
  cfg.plant.vslam_latency_s = 0.1;
  cfg.plant.vslam_dropout_probability = 0.05;
  cfg.plant.seed = 1;
  cfg.estimator.position_noise_m = 0.02;  // the VSLAM's noise is known (configured)
  cfg.estimator.heading_noise_rad = 0.006;
  cfg.estimator.adapt = adapt;
  cfg.trajectory.name = "circle";
  std::string error;
  EXPECT_TRUE(skid::validate(cfg, &error)) << error;
  skid::ReferencePrep prep;  // the reference as the daemon runs it (ends retimed)
  auto traj = skid::make_reference(cfg.platform, cfg.ocp, cfg.trajectory, &prep, &error);
  EXPECT_TRUE(traj) << error;
  Tracking out;
  if (!traj) return out;
  std::FILE* log = std::tmpfile();
  EXPECT_NE(log, nullptr);
  if (!log) return out;
  const skid::ClosedLoopResult r = skid::run_closed_loop(cfg, *traj, log);
  skid::expect_safe(r, cfg.ocp);
  skid::expect_no_fault(r);
  out.slip = r.slip;
  const std::vector<std::string> header = csv_fields(skid::closed_loop_csv_header());
  std::map<std::string, size_t> col;
  for (size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
  std::rewind(log);
  char buf[1024];
  double se = 0, sum = 0, along = 0, cross = 0;
  long n = 0;
  while (std::fgets(buf, sizeof buf, log)) {
    const std::vector<std::string> f = csv_fields(buf);
    if (f.size() != header.size()) continue;
    auto num = [&](const char* k) { return std::stod(f[col[k]]); };
    if (num("time_s") < 10.0) continue;
    const double dx = num("true_x") - num("ref_x"), dy = num("true_y") - num("ref_y");
    const double a = num("ref_alpha");
    const double e = std::hypot(dx, dy);
    se += e * e;
    sum += e;
    along += std::cos(a) * dx + std::sin(a) * dy;
    cross += -std::sin(a) * dx + std::cos(a) * dy;
    ++n;
  }
  std::fclose(log);
  EXPECT_GT(n, 0);
  if (n == 0) return out;
  out.rms_m = std::sqrt(se / n);
  out.avg_m = sum / n;
  out.along_mean_m = along / n;
  out.cross_mean_m = cross / n;
  std::printf("adapt %s: after 10 s avg %.2f RMS %.2f cm, mean along-track %+.2f cm, cross-track "
              "%+.2f cm; slip %.4f %.3f %.3f\n", adapt ? "on " : "off", 100 * out.avg_m,
              100 * out.rms_m, 100 * out.along_mean_m, 100 * out.cross_mean_m,
              out.slip.radius_scale, out.slip.icr_expansion, out.slip.lateral_slip_gain);
  return out;
}

TEST(ClosedLoopAdaptation, MismatchedPlantTracksWithoutBias) {
  // The first 60 s of the circle (the whole lap: skid-eval, docs/estimation.md).
  const Tracking on = run_mismatched(true, 60.0);
  const Tracking off = run_mismatched(false, 60.0);
  // The goals (docs/estimation.md): RMS <= 1.0 cm, |mean along-track error| <= 0.3 cm, asserted
  // as they are. Measured (seed 1): on 0.68 cm RMS, along-track +0.02 cm (cross-track +0.57 cm:
  // the lateral slip, the weakly identifiable one, is at 0.10 of 0.15 after 60 s); off 5.06 cm
  // RMS, along-track -2.84 cm.
  EXPECT_LE(on.rms_m, 0.010);
  EXPECT_LE(std::abs(on.along_mean_m), 0.003);
  // Without adaptation the bias is there: what the test guards against.
  EXPECT_GT(off.rms_m, 2.0 * on.rms_m);
  EXPECT_GT(std::abs(off.along_mean_m), 0.01);
}

// The mismatched plant of docs/estimation.md (wheel radius 0.48 m, ICR expansion 1.5, lateral
// slip 0.15) on the shipped lemniscate, the whole run with the shipped configuration: with the
// estimator's slip in the controller's model the daemon's cycle tracks it like the nominal plant;
// with the nominal slip the model's yaw rate is 1.5 x the plant's and the error is several times
// larger (docs/estimation.md, "Offset-free tracking").
TEST(ClosedLoopAdaptation, TracksTheShippedLemniscateOnAMismatchedPlant) {
  skid::AppConfig cfg;
  cfg.plant.wheel_radius_m = 0.48;
  cfg.plant.icr_expansion = 1.5;
  cfg.plant.lateral_slip_gain = 0.15;
  std::string error;
  skid::ReferencePrep prep;
  const auto traj = skid::make_reference(cfg.platform, cfg.ocp, cfg.trajectory, &prep, &error);
  ASSERT_TRUE(traj) << error;
  const skid::ClosedLoopResult r = skid::run_closed_loop(cfg, *traj, nullptr);
  std::printf("[measured] mismatched plant, whole lemniscate: RMS %.2f cm, max %.2f cm over %ld "
              "RUN cycles; slip handed to the controller: radius scale %.4f, ICR expansion %.3f, "
              "lateral %.3f\n", 100.0 * r.position_error_m.rms(), 100.0 * r.position_error_m.max(),
              r.run_cycles, r.slip.radius_scale, r.slip.icr_expansion, r.slip.lateral_slip_gain);
  skid::expect_safe(r, cfg.ocp);
  skid::expect_no_fault(r);
  EXPECT_EQ(r.final_state, skid::State::kFinished);
  EXPECT_GT(r.run_cycles, 200000);  // the whole lemniscate ran
  // RMS 0.32 cm with the estimator's slip, 1.89 cm with the nominal slip handed to the
  // controller (docs/estimation.md): the bound sits between, 2.4x from each.
  EXPECT_LT(r.position_error_m.rms(), 0.008);
  EXPECT_NEAR(r.slip.icr_expansion, 1.5, 0.05);
}

}  // namespace
