// The reference feasibility check: a tight-turn file is reported where its inner wheel would
// need less than u_min, the built-in references are feasible, and the policy rejects.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "skid/feasibility.hpp"

namespace skid {
namespace {

struct TightTurns {
  std::string path;
  double arc_begin_s[2], arc_end_s[2];  // left turn, then right turn
};

// A file path at 0.25 m/s (smooth 8 s ramps from and to rest): 8 m straight, a quarter turn left
// of radius 1 m, 8 m, a quarter turn right of radius 1 m, 8 m. At 0.25 m/s the inner wheel of a
// 1 m turn runs at (v - c v / R) / r = 0.025 rad/s, far below u_min = 0.1 rad/s.
TightTurns write_tight_turns() {
  const double v_mps = 0.25, ramp_s = 8.0, radius_m = 1.0, straight_m = 8.0;
  const double arc_m = 0.5 * M_PI * radius_m;
  const double length_m = 3.0 * straight_m + 2.0 * arc_m;
  const double dt = 0.001;
  TightTurns out{::testing::TempDir() + "skid_feas_" + std::to_string(::getpid()) + ".csv", {}, {}};
  std::ofstream f(out.path);
  f << std::setprecision(12) << "t,x,y\n";
  double s = 0.0, x = 0.0, y = 0.0, a = 0.0, t = 0.0;
  const double stop_s = length_m - 0.5 * v_mps * ramp_s;  // where the stop ramp begins
  double t_stop = -1.0;
  for (int i = 0; s < length_m; ++i, t += dt) {
    if (i % 100 == 0) f << t << "," << x << "," << y << "\n";
    double v = v_mps;
    if (t < ramp_s) v = v_mps * 0.5 * (1.0 - std::cos(M_PI * t / ramp_s));
    if (s >= stop_s && t_stop < 0.0) t_stop = t;
    if (t_stop >= 0.0) v = std::max(1e-3, v_mps * 0.5 * (1.0 + std::cos(M_PI * (t - t_stop) / ramp_s)));
    const double s1 = straight_m, s2 = s1 + arc_m, s3 = s2 + straight_m, s4 = s3 + arc_m;
    double k = 0.0;
    if (s >= s1 && s < s2) k = 1.0 / radius_m;
    if (s >= s3 && s < s4) k = -1.0 / radius_m;
    const double s_next = s + v * dt;
    for (int j = 0; j < 2; ++j) {
      const double edge = j == 0 ? s1 : s3, edge_end = j == 0 ? s2 : s4;
      if (s < edge && s_next >= edge) out.arc_begin_s[j] = t;
      if (s < edge_end && s_next >= edge_end) out.arc_end_s[j] = t;
    }
    x += v * dt * std::cos(a);
    y += v * dt * std::sin(a);
    a += k * v * dt;
    s = s_next;
  }
  f << t << "," << x << "," << y << "\n";
  return out;
}

TEST(Feasibility, TightTurnsAreReportedAtTheirTimes) {
  const TightTurns file = write_tight_turns();
  std::string err;
  auto tr = load_trajectory_file(file.path, &err);
  ASSERT_TRUE(tr) << err;
  const FeasibilityReport rep = check_feasibility(*tr, Model(PlatformParams{}), OcpParams{});
  std::cout << feasibility_text(rep);
  ASSERT_FALSE(rep.feasible());
  // Each turn: its inner wheel (left for the left turn) below u_min over the turn, by about
  // 0.1 - 0.025 = 0.075 rad/s; the spline overshoots the curvature steps (measured 0.155 and
  // 0.160 rad/s): asserted in (0.06, 0.2).
  for (int j = 0; j < 2; ++j) {
    const int inner = j == 0 ? 1 : 0;
    bool found = false;
    for (const FeasibilityViolation& v : rep.violations) {
      if (v.bound != FeasibilityBound::kSpeedMin || v.wheel != inner) continue;
      if (v.t_end_s < file.arc_begin_s[j] || v.t_begin_s > file.arc_end_s[j]) continue;
      found = true;
      EXPECT_LE(v.t_begin_s, file.arc_begin_s[j] + 1.0) << j;
      EXPECT_GE(v.t_end_s, file.arc_end_s[j] - 1.0) << j;
      EXPECT_GT(v.excess(), 0.06) << j;
      EXPECT_LT(v.excess(), 0.2) << j;
    }
    EXPECT_TRUE(found) << "turn " << j << " at " << file.arc_begin_s[j] << "-" << file.arc_end_s[j]
                       << " s not reported";
  }
  // Nothing reported on the straights between (the ramps included).
  for (const FeasibilityViolation& v : rep.violations) {
    const bool in_turn = (v.t_end_s >= file.arc_begin_s[0] - 2.0 && v.t_begin_s <= file.arc_end_s[0] + 2.0) ||
                         (v.t_end_s >= file.arc_begin_s[1] - 2.0 && v.t_begin_s <= file.arc_end_s[1] + 2.0);
    EXPECT_TRUE(in_turn) << "reported away from the turns at " << v.t_begin_s << "-" << v.t_end_s;
  }
  EXPECT_GT(rep.max_speed_excess_rad_s, 0.06);
  // The text names the times and the wheel.
  const std::string text = feasibility_text(rep);
  EXPECT_NE(text.find("left wheel speed below u_min"), std::string::npos) << text;
  EXPECT_NE(text.find("right wheel speed below u_min"), std::string::npos) << text;
  std::remove(file.path.c_str());
}

TEST(Feasibility, PolicyWarnGoesOnRejectFailsNamingTheKey) {
  const TightTurns file = write_tight_turns();
  std::string err;
  auto tr = load_trajectory_file(file.path, &err);
  ASSERT_TRUE(tr) << err;
  FeasibilityReport rep;
  EXPECT_TRUE(check_reference(*tr, PlatformParams{}, OcpParams{}, FeasibilityPolicy::kWarn, &rep,
                              &err));
  EXPECT_FALSE(rep.feasible());
  err.clear();
  EXPECT_FALSE(check_reference(*tr, PlatformParams{}, OcpParams{}, FeasibilityPolicy::kReject,
                               &rep, &err));
  EXPECT_EQ(err.rfind("trajectory.feasibility: reject: '" + file.path + "' leaves the wheel bounds: t ", 0), 0u)
      << err;
  // The first violation in time, then how many more.
  std::string first = feasibility_text(FeasibilityReport{rep.step_s, {rep.violations[0]}});
  first.pop_back();
  EXPECT_NE(err.find(first + " (and " + std::to_string(rep.violations.size() - 1) + " more)"),
            std::string::npos) << err;
  std::remove(file.path.c_str());
}

TEST(Feasibility, BuiltInAndShippedReferencesAreFeasible) {
  std::vector<std::string> names;
  for (const TrajectoryType& t : trajectory_types()) names.push_back(t.name);
  for (const char* f : {"bump.csv", "arc_with_heading.csv", "ellipse.tum"}) names.push_back(std::string(SKID_SOURCE_DIR) + "/config/trajectories/" + f);
  for (const std::string& n : names) {
    std::string err;
    auto tr = make_trajectory(n, &err);
    ASSERT_TRUE(tr) << n << ": " << err;
    FeasibilityReport rep;
    EXPECT_TRUE(check_reference(*tr, PlatformParams{}, OcpParams{}, FeasibilityPolicy::kReject,
                                &rep, &err))
        << n << ": " << err << "\n" << feasibility_text(rep);
  }
}

}  // namespace
}  // namespace skid
