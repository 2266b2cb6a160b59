// drive.direction (docs/drive_direction.md) in closed loop against the simulated platform (its
// dead zone 0.05 rad/s, compensated by the low-level loop as on the machine): bidirectional
// counter-rotates to align from a start 90 and 180 degrees off and backs up where the reference
// does; forward_only keeps every command in [u_min, u_max] as before, except where the reference
// comes to rest after it has moved (a pause, the end: the wheel floor, docs/velocity.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <string>
#include <unistd.h>
#include <vector>

#include "daemon_core/closed_loop.hpp"
#include "support/closed_loop_safety.hpp"
#include "skid/config.hpp"
#include "skid/reference.hpp"
#include "skid/trajectory_file.hpp"
#include "support/csv_fields.hpp"
#include "support/tight_turns.hpp"

namespace {

// Per-cycle values from the closed loop's CSV log (columns by name from the header).
struct Log {
  std::vector<double> t, pos_err, head_err, cmd_min, ref_speed;
};

struct LoopRun {
  skid::ClosedLoopResult result;
  Log log;
};

LoopRun run(skid::AppConfig cfg, const skid::Trajectory& traj) {
  std::string error;
  EXPECT_TRUE(skid::validate(cfg, &error)) << error;
  char* buf = nullptr;
  size_t len = 0;
  std::FILE* f = open_memstream(&buf, &len);
  LoopRun out;
  out.result = skid::run_closed_loop(cfg, traj, f);
  std::fclose(f);
  EXPECT_TRUE(out.result.error.empty()) << out.result.error;
  const auto cols = csv_fields(skid::closed_loop_csv_header());
  auto col = [&](const char* n) {
    return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin());
  };
  const std::size_t t = col("time_s"), pe = col("pos_err_m"), he = col("heading_err_rad"),
                    cr = col("cmd_right"), cl = col("cmd_left"), rx = col("ref_x");
  const std::string text(buf, len);
  std::free(buf);
  double prev_x = 0.0, prev_t = 0.0;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t end = text.find('\n', pos);
    const auto row = csv_fields(text.substr(pos, end - pos));
    pos = end == std::string::npos ? text.size() : end + 1;
    const auto v = [&](std::size_t i) { return std::atof(row[i].c_str()); };
    out.log.t.push_back(v(t));
    out.log.pos_err.push_back(v(pe));
    out.log.head_err.push_back(v(he));
    out.log.cmd_min.push_back(std::min(v(cr), v(cl)));
    // Reference speed along x (the reversing file runs along the x axis).
    out.log.ref_speed.push_back(v(t) > prev_t ? (v(rx) - prev_x) / (v(t) - prev_t) : 0.0);
    prev_x = v(rx);
    prev_t = v(t);
  }
  std::printf("%s: pos avg %.2f rms %.2f max %.2f cm, min command %.3f rad/s\n",
              traj.name().c_str(), 100 * out.result.position_error_m.avg(),
              100 * out.result.position_error_m.rms(), 100 * out.result.position_error_m.max(),
              *std::min_element(out.log.cmd_min.begin(), out.log.cmd_min.end()));
  return out;
}

// The time after which the platform stays aligned: position error <= 5 cm and heading error
// <= 0.1 rad from then on (the goal "aligned, then <= 5 cm").
double aligned_after_s(const Log& log) {
  double t = 0.0;
  for (std::size_t i = 0; i < log.t.size(); ++i)
    if (log.pos_err[i] > 0.05 || log.head_err[i] > 0.1) t = log.t[i];
  return t;
}

skid::AppConfig start_off(double heading_rad, skid::DriveDirection direction,
                           skid::SolverBackend backend, double rate_hz, double duration_s,
                           int max_iter = 1) {
  skid::AppConfig cfg;
  cfg.ocp.direction = direction;
  cfg.solver.backend = backend;
  cfg.solver.common.max_iter = max_iter;
  cfg.sim.control_rate_hz = rate_hz;
  cfg.sim.duration_s = duration_s;
  cfg.sim.initial_offset = skid::Pose(0.0, 0.0, heading_rad);
  return cfg;
}

std::unique_ptr<skid::Trajectory> circle() {
  std::string error;
  auto t = skid::make_trajectory("circle", &error);
  EXPECT_TRUE(t) << error;
  return t;
}

struct StartCase {
  const char* name;
  double heading_rad;
  skid::SolverBackend backend;
  double rate_hz;
  double max_aligned_s;  // bound
  double duration_s;     // Ipopt at ~1 ms a solve: a shorter run (10 s after the bound)
  int max_iter;          // solver iterations per control cycle
};

class BidirectionalStart : public ::testing::TestWithParam<StartCase> {};

// The sent stream rate-limited per control period as the daemon's (docs/safety.md, "Rate
// limit"; expect_safe) and the trajectory clock waiting while it turns in place (StartAlignment,
// drive.align_heading_rad 0.1). Measured (seed 1): rti 90 deg aligned after 8.96 s (-90 deg:
// 9.05 s; the clock waited 6.4 / 6.3 s), 180 deg after 13.09 s (waited 10.5 s); at most 3.5 cm
// off the reference throughout. Ipopt at 100 Hz, 3 iterations a cycle, 90 deg: 8.96 s (with
// one, the limited-memory Hessian restarting at every solve, the turn crawls: 12-14 s, load
// dependent through Ipopt's wall-clock limit). Bounds: aligned measured + 25 %; the position
// error never above the goal's 5 cm (measured 3.5 cm) while it turns in place.
TEST_P(BidirectionalStart, CounterRotatesAlignsAndThenTracks) {
  const StartCase& c = GetParam();
  const auto traj = circle();
  const skid::AppConfig cfg = start_off(c.heading_rad, skid::DriveDirection::kBidirectional,
                                         c.backend, c.rate_hz, c.duration_s, c.max_iter);
  const LoopRun r = run(cfg, *traj);
  skid::expect_safe(r.result, cfg.ocp);
  EXPECT_EQ(r.result.fallbacks, 0);
  const double aligned = aligned_after_s(r.log);
  std::printf("%s: aligned after %.2f s, the clock waited %.2f s\n", c.name, aligned,
              r.result.align_wait_cycles / c.rate_hz);
  EXPECT_LE(aligned, c.max_aligned_s);
  EXPECT_LT(aligned, c.duration_s - 5.0) << "aligned before the end of the run";
  // The reference did not run away while the platform turned: within 5 cm all the way.
  EXPECT_LE(r.result.position_error_m.max(), 0.05);
  EXPECT_GT(r.result.align_wait_cycles, 0);
  // It turned its wheels against each other: one wheel well below zero (not merely the dead zone).
  EXPECT_LT(*std::min_element(r.log.cmd_min.begin(), r.log.cmd_min.end()), -0.3);
}

const StartCase kStarts[] = {
    {"rti90", M_PI / 2, skid::SolverBackend::kRti, 1000, 11.5, 45.0, 1},
    {"rtiminus90", -M_PI / 2, skid::SolverBackend::kRti, 1000, 11.5, 45.0, 1},
    {"rti180", M_PI, skid::SolverBackend::kRti, 1000, 16.5, 45.0, 1},
#if SKID_WITH_IPOPT
    {"ipopt90", M_PI / 2, skid::SolverBackend::kIpopt, 100, 11.5, 25.0, 3},
#endif
};

INSTANTIATE_TEST_SUITE_P(Starts, BidirectionalStart, ::testing::ValuesIn(kStarts),
                         [](const auto& info) { return std::string(info.param.name); });

// forward_only (the default) from the same 90 degree start: every command stays in
// [u_min, u_max] (the paper's box), so it loops around instead of turning in place.
TEST(ForwardOnly, NinetyDegreesOffKeepsEveryCommandAtOrAboveUMin) {
  const auto traj = circle();
  skid::AppConfig cfg = start_off(M_PI / 2, skid::DriveDirection::kForwardOnly,
                                   skid::SolverBackend::kRti, 1000, 45.0);
  // The daemon never starts this far off forward only (its start gate), nor goes on metres off
  // the path (its off-path guard): both opened, so that the controller's box is what is tested.
  cfg.daemon.start.max_heading_error_rad = 3.1;
  cfg.daemon.max_path_heading_error_rad = 3.1;
  cfg.daemon.max_path_error_m = 5.0;
  const LoopRun r = run(cfg, *traj);
  skid::expect_safe(r.result, cfg.ocp);
  skid::expect_no_fault(r.result);
  EXPECT_EQ(r.result.fallbacks, 0);
  ASSERT_FALSE(r.log.cmd_min.empty());
  EXPECT_GE(*std::min_element(r.log.cmd_min.begin(), r.log.cmd_min.end()),
            cfg.ocp.u_min.minCoeff() - 1e-9);
  // Measured: 1.25 m off while it loops around.
  EXPECT_GT(r.result.position_error_m.max(), 0.5);
}

// The same start with the shipped gate: the daemon holds it (HOLD, never a RUN command), with the
// reason, instead of looping round metres off the path.
TEST(ForwardOnly, NinetyDegreesOffIsHeldByTheStartGate) {
  const auto traj = circle();
  const skid::AppConfig cfg = start_off(M_PI / 2, skid::DriveDirection::kForwardOnly,
                                         skid::SolverBackend::kRti, 1000, 5.0);
  const skid::ClosedLoopResult r = skid::run_closed_loop(cfg, *traj, nullptr);
  EXPECT_EQ(r.error, "never started: start gate (start_heading_error)");
  EXPECT_EQ(r.run_entries, 0);
  EXPECT_EQ(r.final_state, skid::State::kWaitData);
  EXPECT_GT(r.gate.blocked_cycles, 4000);
  EXPECT_EQ(r.gate.last_reason, "start_heading_error");
}

// A file path along x: 3 m forward at 0.2 m/s (8 s cosine ramps), 4 s at rest, 3 m back (or,
// second_leg 1, 3 m on forward).
std::string write_reversing_file(int second_leg = -1) {
  const std::string path = ::testing::TempDir() + (second_leg < 0 ? "skid_reverse_" : "skid_pause_") +
                           std::to_string(::getpid()) + ".csv";
  std::ofstream f(path);
  f << std::setprecision(10) << "t,x,y\n";
  const double v = 0.2, ramp = 8.0, length = 3.0, dt = 0.01;
  const double cruise = (length - v * ramp) / v;
  double t = 0.0, x = 0.0;
  long i = 0;
  auto emit = [&]() {
    if (i++ % 10 == 0) f << t << "," << x << ",0\n";
  };
  for (int sign : {1, second_leg}) {
    for (double s = 0.0; s < 2 * ramp + cruise; s += dt, t += dt) {
      emit();
      const double speed = s < ramp           ? v * 0.5 * (1 - std::cos(M_PI * s / ramp))
                           : s < ramp + cruise ? v
                                               : v * 0.5 * (1 + std::cos(M_PI * (s - ramp - cruise) / ramp));
      x += sign * speed * dt;
    }
    if (sign > 0)
      for (double s = 0.0; s < 4.0; s += dt, t += dt) emit();
  }
  f << t << "," << x << ",0\n";
  return path;
}

TEST(Bidirectional, BacksUpWhereTheReferenceDoes) {
  const std::string path = write_reversing_file();
  std::string error;
  auto traj = skid::load_trajectory_file(path, &error);
  ASSERT_TRUE(traj) << error;
  skid::AppConfig cfg;
  cfg.ocp.direction = skid::DriveDirection::kBidirectional;
  // The check: feasible both ways, not forward only (the reverse leg is reported).
  skid::FeasibilityReport rep = skid::check_feasibility(*traj, skid::Model(cfg.platform), cfg.ocp);
  EXPECT_TRUE(rep.feasible()) << skid::feasibility_text(rep);
  skid::OcpParams fwd;
  rep = skid::check_feasibility(*traj, skid::Model(cfg.platform), fwd);
  ASSERT_FALSE(rep.feasible());
  for (const auto& v : rep.violations) {
    EXPECT_EQ(v.bound, skid::FeasibilityBound::kSpeedMin);
    EXPECT_GT(v.t_begin_s, 26.0) << "only the reverse leg (after 26 s) is infeasible";
  }
  const LoopRun r = run(cfg, *traj);
  skid::expect_safe(r.result, cfg.ocp);
  EXPECT_EQ(r.result.fallbacks, 0);
  // The reference really backs up: 0.2 m/s backwards on the return leg.
  EXPECT_LT(*std::min_element(r.log.ref_speed.begin(), r.log.ref_speed.end()), -0.15);
  EXPECT_LT(*std::min_element(r.log.cmd_min.begin(), r.log.cmd_min.end()), -0.3);
  // Measured 0.37 / 0.45 / 0.95 cm avg / RMS / max (forward only: 109 / 185 / 440 cm). Bound
  // 1.5x the measured maximum.
  EXPECT_LE(r.result.position_error_m.max(), 0.015);
  std::remove(path.c_str());
}

// Forward only, a pause mid-path (the reference at rest for 4 s): the wheel floor is released
// there (docs/velocity.md, "The stop at rest"), so the platform stands at the pause point and
// goes on with the reference. With u_min held through the pause it would run on at u_min
// (0.05 m/s, 20 cm in 4 s).
TEST(ForwardOnly, StandsStillThroughAPauseAndGoesOn) {
  const std::string path = write_reversing_file(1);
  std::string error;
  auto traj = skid::load_trajectory_file(path, &error);
  ASSERT_TRUE(traj) << error;
  // The pause, from the reference itself: at rest between the two legs.
  double pause_begin = -1.0, pause_end = -1.0;
  for (double t = 5.0; t < traj->duration_s() - 5.0; t += 0.01) {
    const bool rest = std::abs(traj->sample(t).speed_mps) < 1e-3;
    if (rest && pause_begin < 0.0) pause_begin = t;
    if (!rest && pause_begin >= 0.0 && pause_end < 0.0) pause_end = t;
  }
  ASSERT_GT(pause_begin, 20.0);
  ASSERT_GT(pause_end - pause_begin, 3.5);
  const skid::AppConfig cfg;  // forward only, rti, 1 kHz
  const LoopRun r = run(cfg, *traj);
  skid::expect_safe(r.result, cfg.ocp);
  EXPECT_EQ(r.result.fallbacks, 0);
  double pause_err = 0.0, pause_cmd = 1.0, after_err = 0.0;
  for (std::size_t i = 0; i < r.log.t.size(); ++i) {
    const double t = r.log.t[i];
    if (t > pause_begin + 1.0 && t < pause_end) {
      pause_err = std::max(pause_err, r.log.pos_err[i]);
      pause_cmd = std::min(pause_cmd, r.log.cmd_min[i]);
    }
    if (t > pause_end) after_err = std::max(after_err, r.log.pos_err[i]);
  }
  std::printf("pause %.2f-%.2f s: max error %.2f cm, min command %.4f rad/s; after it max %.2f cm\n",
              pause_begin, pause_end, 100 * pause_err, pause_cmd, 100 * after_err);
  EXPECT_LT(pause_err, 0.02);    // stands at the pause point
  EXPECT_LT(pause_cmd, 0.01);    // with the wheels (nearly) at rest
  EXPECT_LT(after_err, 0.03);    // and goes on with the reference
  std::remove(path.c_str());
}

// trajectory.feasibility: rescale on the tight-turn file (docs/rescale.md), bidirectional (the
// inner wheel's 0.025 rad/s is inside [-u_max, u_max]; what the file breaks is u_max on the outer
// wheel and the wheel accelerations at the curvature steps): the slower schedule is tracked with
// no excursion above 3 cm (the goal), and the slowdown is reported. Without it the
// same file is tracked worse.
TEST(Rescale, TightTurnsSlowedAreTrackedWithin3cm) {
  const skid::TightTurns file = skid::write_tight_turns();
  std::string error;
  skid::AppConfig cfg;
  cfg.ocp.direction = skid::DriveDirection::kBidirectional;
  std::unique_ptr<skid::Trajectory> as_is = skid::load_trajectory_file(file.path, &error);
  std::unique_ptr<skid::Trajectory> slowed = skid::load_trajectory_file(file.path, &error);
  ASSERT_TRUE(as_is && slowed) << error;
  skid::ReferencePrep prep;
  cfg.trajectory.feasibility = skid::FeasibilityPolicy::kRescale;
  ASSERT_TRUE(skid::prepare_reference(&slowed, cfg.platform, cfg.ocp, cfg.trajectory, &prep, &error));
  const skid::FeasibilityReport& rep = prep.feasibility;
  const skid::RescaleReport& rs = prep.rescale;
  std::printf("%s", skid::rescale_text(rs).c_str());
  ASSERT_TRUE(rs.rescaled());
  EXPECT_TRUE(rep.feasible()) << skid::feasibility_text(rep);
  const LoopRun r = run(cfg, *slowed);
  skid::expect_safe(r.result, cfg.ocp);
  EXPECT_EQ(r.result.fallbacks, 0);
  EXPECT_LE(r.result.position_error_m.max(), 0.03);
  const LoopRun w = run(cfg, *as_is);
  EXPECT_GT(w.result.position_error_m.max(), r.result.position_error_m.max());
  std::remove(file.path.c_str());
}

}  // namespace
