// Closed-loop tracking against the simulated platform (skid::run_closed_loop), in simulated time.
// Bounds are the targets with margin for noise; every run is deterministic for its seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "daemon_core/closed_loop.hpp"
#include "support/closed_loop_safety.hpp"
#include "skid/reference.hpp"
#include "skid/config.hpp"
#include "support/csv_fields.hpp"
#include "support/csv_fields.hpp"

namespace {

struct Case {
  std::string trajectory;
  skid::SolverBackend backend;
  skid::EffortTerm effort;
  double control_rate_hz;
  double duration_s;  // 0: the whole trajectory (one lap with ramps)
};

skid::ClosedLoopResult run(const Case& c) {
  skid::AppConfig cfg;
  cfg.solver.backend = c.backend;
  cfg.ocp.effort = c.effort;
  cfg.sim.control_rate_hz = c.control_rate_hz;
  cfg.sim.duration_s = c.duration_s;
  std::string error;
  EXPECT_TRUE(skid::validate(cfg, &error)) << error;
  cfg.trajectory.name = c.trajectory;
  skid::ReferencePrep prep;  // the reference as the daemon runs it (ends retimed)
  auto traj = skid::make_reference(cfg.platform, cfg.ocp, cfg.trajectory, &prep, &error);
  EXPECT_TRUE(traj) << error;
  if (!traj) return {};
  auto r = skid::run_closed_loop(cfg, *traj, nullptr);
  EXPECT_TRUE(r.error.empty()) << r.error;
  std::printf("%s: cycles %ld, pos avg %.2f rms %.2f max %.2f cm, meas rms %.2f cm, "
              "vel rms %.2f mm/s (after %.0f s %.2f), fallbacks %ld, max |du| %.3f rad/s^2\n",
              c.trajectory.c_str(), r.cycles, 100 * r.position_error_m.avg(),
              100 * r.position_error_m.rms(), 100 * r.position_error_m.max(),
              100 * r.position_error_measured_m.rms(), 1000 * r.velocity_error_mps.rms(),
              skid::ClosedLoopResult::kSettleS, 1000 * r.velocity_error_settled_mps.rms(),
              r.fallbacks, r.max_command_rate_rad_s2);
  return r;
}

// Bounds reached here with margin (measured values in the README); the ceiling is 6 cm.
// Measured (fix_gain 0.2, seed 1): position RMS circle 0.98 cm, lemniscate 0.69 cm, repeated
// lemniscates 0.50 cm with either backend; velocity RMS 8.4 / 6.9 / 5.7 mm/s.
constexpr double SKID_CIRCLE_RMS_M = 0.015;
constexpr double SKID_LEMNISCATE_RMS_M = 0.012;
constexpr double SKID_MULTI_RMS_M = 0.009;
constexpr double SKID_VELOCITY_RMS_MPS = 0.011;

// The default settings (effort deviation, q_rate [20, 20, 2], the wheel floor released for the
// stop at rest) on the default plant, velocity RMS |true speed - reference speed| over the whole
// run and after the start transient (ClosedLoopResult::kSettleS); measured (README "Measured",
// seed 1) circle 2.35 / 1.54, lemniscate 1.97 / 1.50, repeated lemniscates 1.65 / 1.47 mm/s
// (before the release, u_min to the end: 3.16 / 2.67, 2.50 / 2.18, 1.90 / 1.75; docs/velocity.md);
// bound 1.15 x measured: other plant seeds move it by a few per cent (floating-point differences
// between builds move a closed loop like another seed). The goal, 2 mm/s after 10 s and
// 4 mm/s whole, is asserted on top.
struct VelocityBound {
  double whole_mps, settled_mps;
};
VelocityBound default_velocity_bound(const std::string& trajectory) {
  if (trajectory == "circle") return {1.15 * 0.00235, 1.15 * 0.00154};
  if (trajectory == "lemniscate") return {1.15 * 0.00197, 1.15 * 0.00150};
  return {1.15 * 0.00165, 1.15 * 0.00147};
}

}  // namespace

#if SKID_WITH_IPOPT
// The paper's settings (Ipopt, limited-memory BFGS, one iteration per 1 ms cycle, |u|_R), one
// whole lap of each trajectory including the start from rest and the stop.
TEST(ClosedLoop, PaperSettingsCircleFullLap) {
  skid::OcpParams ocp;
  const auto r = run({"circle", skid::SolverBackend::kIpopt, skid::EffortTerm::kAbsolute, 1000, 0});
  skid::expect_safe(r, ocp);
  EXPECT_LE(r.position_error_m.rms(), SKID_CIRCLE_RMS_M);
  EXPECT_EQ(r.fallbacks, 0);
}

TEST(ClosedLoop, PaperSettingsLemniscateFullLap) {
  skid::OcpParams ocp;
  const auto r =
      run({"lemniscate", skid::SolverBackend::kIpopt, skid::EffortTerm::kAbsolute, 1000, 0});
  skid::expect_safe(r, ocp);
  EXPECT_LE(r.position_error_m.rms(), SKID_LEMNISCATE_RMS_M);
  EXPECT_EQ(r.fallbacks, 0);
}
#endif  // SKID_WITH_IPOPT

// The structured backend on whole laps, both effort terms: same bounds, plus velocity, and the
// deviation term |u - u_ff|_R must not track worse than the paper's |u|_R.
class RtiFullLap : public ::testing::TestWithParam<std::string> {};

TEST_P(RtiFullLap, TracksWithBothEffortTermsAndDeviationIsNotWorse) {
  skid::OcpParams ocp;
  const std::string name = GetParam();
  const double bound = name == "circle"       ? SKID_CIRCLE_RMS_M
                       : name == "lemniscate" ? SKID_LEMNISCATE_RMS_M
                                              : SKID_MULTI_RMS_M;
  const auto a = run({name, skid::SolverBackend::kRti, skid::EffortTerm::kAbsolute, 1000, 0});
  const auto d = run({name, skid::SolverBackend::kRti, skid::EffortTerm::kDeviation, 1000, 0});
  for (const auto* r : {&a, &d}) {
    skid::expect_safe(*r, ocp);
    EXPECT_LE(r->position_error_m.rms(), bound);
    EXPECT_LE(r->velocity_error_mps.rms(), SKID_VELOCITY_RMS_MPS);
    EXPECT_EQ(r->fallbacks, 0);
  }
  EXPECT_LE(d.position_error_m.rms(), a.position_error_m.rms() + 1e-4);
  // The default settings (d): the VSLAM noise of the estimate must stay out of the speed.
  const VelocityBound v = default_velocity_bound(name);
  EXPECT_LE(d.velocity_error_mps.rms(), v.whole_mps);
  EXPECT_LE(d.velocity_error_settled_mps.rms(), v.settled_mps);
  EXPECT_LE(d.velocity_error_mps.rms(), 0.004);
  EXPECT_LE(d.velocity_error_settled_mps.rms(), 0.002);
}

INSTANTIATE_TEST_SUITE_P(Trajectories, RtiFullLap,
                         ::testing::Values("circle", "lemniscate", "multi-lemniscate"),
                         [](const auto& info) {
                           std::string n = info.param;
                           n.erase(std::remove(n.begin(), n.end(), '-'), n.end());
                           return n;
                         });

// A start 0.3 m to the side and 0.1 rad off the reference: the loop converges onto it.
TEST(ClosedLoop, RecoversFromAnInitialOffset) {
  skid::AppConfig cfg;
  cfg.solver.backend = skid::SolverBackend::kRti;
  cfg.sim.duration_s = 60.0;
  cfg.sim.initial_offset = skid::Pose(0.0, 0.3, 0.1);
  cfg.trajectory.name = "circle";
  std::string error;
  skid::ReferencePrep prep;  // the reference as the daemon runs it (ends retimed)
  auto traj = skid::make_reference(cfg.platform, cfg.ocp, cfg.trajectory, &prep, &error);
  ASSERT_TRUE(traj) << error;
  // The whole run and its last 20 s, separately, from the per-cycle log.
  char* buf = nullptr;
  size_t len = 0;
  std::FILE* log = open_memstream(&buf, &len);
  const auto r = skid::run_closed_loop(cfg, *traj, log);
  std::fclose(log);
  ASSERT_TRUE(r.error.empty()) << r.error;
  skid::expect_safe(r, cfg.ocp);
  EXPECT_GT(r.position_error_m.max(), 0.25);  // the offset was really there
  std::string text(buf, len);
  std::free(buf);
  // The log has no header row: columns by name from closed_loop_csv_header().
  const auto columns = csv_fields(skid::closed_loop_csv_header());
  const auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(columns.begin(), columns.end(), name) - columns.begin());
  };
  const std::size_t t_col = col("time_s"), err_col = col("pos_err_m");
  ASSERT_LT(err_col, columns.size());
  ASSERT_LT(t_col, columns.size());
  double late_max = 0.0;
  long rows = 0, late_rows = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t end = text.find('\n', pos);
    const auto row = csv_fields(text.substr(pos, end - pos));
    pos = end == std::string::npos ? text.size() : end + 1;
    ASSERT_EQ(row.size(), columns.size()) << "row " << rows;
    ++rows;
    if (std::atof(row[t_col].c_str()) > 40.0) {
      late_max = std::max(late_max, std::atof(row[err_col].c_str()));
      ++late_rows;
    }
  }
  EXPECT_EQ(rows, r.cycles) << "one row per cycle, the first included";
  EXPECT_GT(late_rows, 0);
  std::printf("late max position error %.5f m\n", late_max);
  // Measured 0.58 cm with the default seed, 0.49-0.80 cm over plant seeds 1-10; bound 1.5x the
  // worst seed.
  EXPECT_LT(late_max, 0.012);
}
