// The reference feasibility check: a tight-turn file is reported where its inner wheel would
// need less than u_min, the built-in references are feasible, and the policy rejects.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <unistd.h>

#include "skid/reference.hpp"
#include "skid/names.hpp"
#include "skid/trajectory_file.hpp"
#include "support/tight_turns.hpp"

namespace skid {
namespace {

// trajectory.feasibility: rescale with the ends as they are (the creep tests are below).
TrajectoryConfig rescale_only() {
  TrajectoryConfig tc;
  tc.feasibility = FeasibilityPolicy::kRescale;
  tc.rest_ends = RestEnds::kKeep;
  return tc;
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

// The share of the duration outside the bounds (docs/references.md, "The feasibility report's
// share"): the union of the stretches, so two wheels outside over the same turn count once; the
// two turns of the tight-turns file are each a few seconds of a ~100 s reference; a feasible
// reference has none, and the start-up report says the share.
TEST(Feasibility, TheShareOutsideIsTheUnionOfTheStretches) {
  const TightTurns file = write_tight_turns();
  std::string err;
  auto tr = load_trajectory_file(file.path, &err);
  ASSERT_TRUE(tr) << err;
  const FeasibilityReport rep = check_feasibility(*tr, Model(PlatformParams{}), OcpParams{});
  ASSERT_FALSE(rep.feasible());
  double sum = 0.0, longest = 0.0;
  for (const FeasibilityViolation& v : rep.violations) {
    sum += v.t_end_s - v.t_begin_s + rep.step_s;
    longest = std::max(longest, v.t_end_s - v.t_begin_s + rep.step_s);
  }
  const double d = tr->duration_s();
  EXPECT_GE(rep.outside_share, longest / d - 1e-12);
  EXPECT_LE(rep.outside_share, sum / d + 1e-12);
  EXPECT_LT(rep.outside_share, 0.5);
  // Both turns: at least the two turns' inner-wheel stretches, which do not overlap.
  EXPECT_GE(rep.outside_share, (file.arc_end_s[0] - file.arc_begin_s[0] + file.arc_end_s[1] -
                                file.arc_begin_s[1]) / d * 0.5);
  auto circle = make_trajectory("circle", &err);
  ASSERT_TRUE(circle) << err;
  EXPECT_EQ(check_feasibility(*circle, Model(PlatformParams{}), OcpParams{}).outside_share, 0.0);
  ReferencePrep prep;
  prep.feasibility = rep;
  EXPECT_NE(reference_prep_text(prep, "").find(" % of its duration"), std::string::npos);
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

// Every policy of trajectory.feasibility where a run gets its reference (make_reference, as
// skid-nmpcd and skid-eval do): only reject refuses the tight turns, naming the key; warn and
// rescale go on with the report; a reference within the bounds passes every policy.
TEST(Feasibility, EveryPolicyWhereARunGetsItsReference) {
  const TightTurns file = write_tight_turns();
  for (const auto& entry : EnumNames<FeasibilityPolicy>::kTable) {
    for (const bool tight : {true, false}) {
      TrajectoryConfig tc;
      tc.name = tight ? file.path : "lemniscate";
      tc.feasibility = entry.value;
      ReferencePrep prep;
      std::string err;
      const std::unique_ptr<Trajectory> t = make_reference(PlatformParams{}, OcpParams{}, tc, &prep, &err);
      const bool refuse = tight && entry.value == FeasibilityPolicy::kReject;
      EXPECT_EQ(t == nullptr, refuse) << entry.name << " on " << tc.name << ": " << err;
      if (refuse) {
        EXPECT_EQ(err.rfind("trajectory.feasibility: reject: '" + file.path + "'", 0), 0u) << err;
      } else if (t) {
        // Forward only, the tight turns stay below u_min under rescale too: reported either way.
        EXPECT_EQ(prep.feasibility.feasible(), !tight) << entry.name;
      }
    }
  }
  std::remove(file.path.c_str());
}

// rescale, both ways: the rescaled tight turns are within every bound (the outer wheel's
// 0.98 rad/s against u_max 0.8 and the curvature steps' wheel accelerations), slowed only around
// the turns, on the same path, and the stretches are reported.
TEST(Rescale, BidirectionalTightTurnsBecomeFeasibleSlowedOnlyAtTheTurns) {
  const TightTurns file = write_tight_turns();
  std::string err;
  std::unique_ptr<Trajectory> tr = load_trajectory_file(file.path, &err);
  ASSERT_TRUE(tr) << err;
  const double old_duration = tr->duration_s();
  const ReferenceSample old_end = tr->sample(old_duration);
  OcpParams ocp;
  ocp.direction = DriveDirection::kBidirectional;
  ReferencePrep prep;
  ASSERT_TRUE(prepare_reference(&tr, PlatformParams{}, ocp, rescale_only(), &prep, &err));
  const FeasibilityReport& rep = prep.feasibility;
  const RescaleReport& rs = prep.rescale;
  std::cout << rescale_text(rs) << feasibility_text(rep);
  EXPECT_TRUE(rep.feasible()) << feasibility_text(rep);
  ASSERT_TRUE(rs.rescaled());
  EXPECT_EQ(tr->name(), file.path);
  EXPECT_NEAR(tr->duration_s(), old_duration + rs.added_s, 1e-9);
  EXPECT_GT(rs.added_s, 0.5);
  double sum = 0.0;
  for (const RescaleStretch& st : rs.stretches) {
    sum += st.added_s();
    EXPECT_GT(st.min_ratio, 0.05);
    EXPECT_LT(st.min_ratio, 0.999);
    // Every stretch touches a turn (within 3 s: braking before, speeding up after).
    bool near_turn = false;
    for (int j = 0; j < 2; ++j)
      near_turn = near_turn || (st.t_end_s >= file.arc_begin_s[j] - 3.0 &&
                                st.t_begin_s <= file.arc_end_s[j] + 3.0);
    EXPECT_TRUE(near_turn) << st.t_begin_s << "-" << st.t_end_s;
  }
  // (Up to the time of nodes slowed by less than 0.1 %, which no stretch counts.)
  EXPECT_NEAR(sum, rs.added_s, 1e-3);
  // The same path: it ends where the original ends, at rest, and passes the same points.
  const ReferenceSample end = tr->sample(tr->duration_s());
  EXPECT_LT((end.pose - old_end.pose).norm(), 1e-9);
  EXPECT_EQ(end.speed_mps, 0.0);
  EXPECT_LT((tr->sample(2.0).pose - load_trajectory_file(file.path, &err)->sample(2.0).pose).norm(),
            1e-12) << "not slowed on the start ramp";
  std::remove(file.path.c_str());
}

// Forward only: slowing cannot lift the inner wheel of a turn too tight for any speed to u_min;
// rescale still meets u_max and the accelerations it can, and the check after it reports u_min.
TEST(Rescale, ForwardOnlyLeavesTheUMinViolationsReported) {
  const TightTurns file = write_tight_turns();
  std::string err;
  std::unique_ptr<Trajectory> tr = load_trajectory_file(file.path, &err);
  ASSERT_TRUE(tr) << err;
  ReferencePrep prep;
  ASSERT_TRUE(prepare_reference(&tr, PlatformParams{}, OcpParams{}, rescale_only(), &prep, &err));
  const FeasibilityReport& rep = prep.feasibility;
  const RescaleReport& rs = prep.rescale;
  std::cout << rescale_text(rs) << feasibility_text(rep);
  EXPECT_TRUE(rs.rescaled());
  ASSERT_FALSE(rep.feasible());
  bool u_min = false;
  for (const FeasibilityViolation& v : rep.violations) {
    EXPECT_NE(v.bound, FeasibilityBound::kSpeedMax) << "u_max is what slowing fixes";
    u_min = u_min || v.bound == FeasibilityBound::kSpeedMin;
  }
  EXPECT_TRUE(u_min);
  std::remove(file.path.c_str());
}

// A feasible reference is not touched: the same object, nothing reported.
TEST(Rescale, FeasibleReferencesAreLeftAsTheyAre) {
  std::string err;
  std::unique_ptr<Trajectory> tr = make_trajectory("circle", &err);
  ASSERT_TRUE(tr) << err;
  const Trajectory* before = tr.get();
  ReferencePrep prep;
  ASSERT_TRUE(prepare_reference(&tr, PlatformParams{}, OcpParams{}, rescale_only(), &prep, &err));
  const RescaleReport& rs = prep.rescale;
  EXPECT_TRUE(prep.feasibility.feasible());
  EXPECT_EQ(tr.get(), before);
  EXPECT_FALSE(rs.rescaled());
  EXPECT_EQ(rescale_text(rs), "not slowed\n");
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
