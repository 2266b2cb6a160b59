// Ends that the platform can follow (docs/references.md, "Ends" and "Geometric paths"):
// a reference that starts faster than the platform moves, or ends moving, is ramped there at the
// wheel acceleration bound. The hazards asserted: the ramped reference starts at the platform's
// speed and ends at rest, never asks a wheel for more than the acceleration bound, and is the same
// path (every pose on the original's); a geometric path (no time stamps) is scheduled rest to
// rest within the wheel bounds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <unistd.h>

#include "skid/reference.hpp"
#include "skid/trajectory_file.hpp"

namespace skid {
namespace {

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = "/tmp/skid_ramp_" + std::to_string(getpid()) + "_" + name;
  std::ofstream(path) << text;
  return path;
}

// t,x,y of a straight run at v_mps from t = 0 (a file cut from a longer run), then, with
// lane_m != 0, a lane change of lane_m over 50 s (a smooth cosine step, 15 m at 0.3 m/s), then
// straight again.
std::string at_speed_csv(double v_mps, double duration_s, double lane_m) {
  std::ostringstream o;
  o.precision(10);
  o << "t,x,y\n";
  for (int i = 0; i * 0.1 <= duration_s + 1e-9; ++i) {
    const double t = i * 0.1, x = v_mps * t;
    const double u = std::clamp((t - 10.0) / 50.0, 0.0, 1.0);
    o << t << "," << x << "," << lane_m * 0.5 * (1.0 - std::cos(M_PI * u)) << "\n";
  }
  return o.str();
}

double distance_to_path(const Trajectory& original, const Vec2& q) {
  double best = 1e9;
  for (double s = 0.0; s <= original.duration_s(); s += 0.002)
    best = std::min(best, (original.sample(s).pose.head<2>() - q).norm());
  return best;
}

// Wheel accelerations of the reference by finite differences, the largest share of the bound.
double accel_share(const Trajectory& r, const OcpParams& ocp, double from_s, double to_s) {
  const Model model{PlatformParams{}};
  const double dt = 0.01;
  double worst = 0.0;
  WheelSpeeds prev = model.wheel_speeds(r.sample(from_s).speed_mps, r.sample(from_s).yaw_rate_radps);
  for (double t = from_s + dt; t <= to_s; t += dt) {
    const ReferenceSample s = r.sample(t);
    const WheelSpeeds u = model.wheel_speeds(s.speed_mps, s.yaw_rate_radps);
    for (int i = 0; i < 2; ++i)
      worst = std::max(worst, std::abs(u(i) - prev(i)) / dt / std::min(ocp.du_max[i], -ocp.du_min[i]));
    prev = u;
  }
  return worst;
}

struct Ramped {
  std::unique_ptr<Trajectory> original, ramped;
  RampReport report;
};

Ramped ramp(const std::string& csv, const std::string& name, double platform_speed_mps = 0.0) {
  const std::string path = write_file(name, csv);
  std::string err;
  Ramped r;
  r.original = load_trajectory_file(path, &err);
  EXPECT_TRUE(r.original) << err;
  auto copy = load_trajectory_file(path, &err);
  std::remove(path.c_str());
  if (!r.original || !copy) return r;
  PlatformStart start;
  start.speed_mps = platform_speed_mps;
  r.ramped = ramp_moving_ends(std::move(copy), Model(PlatformParams{}), OcpParams{}, start, &r.report);
  std::printf("%s: %s", name.c_str(), ramp_text(r.report).c_str());
  return r;
}

TEST(RampMovingEnds, AStartAtSpeedRampsFromRestWithinTheBoundsOnTheSamePath) {
  for (double lane_m : {0.0, 3.5}) {
    const Ramped r = ramp(at_speed_csv(0.3, 80.0, lane_m), "at_speed.csv");
    ASSERT_TRUE(r.ramped);
    EXPECT_TRUE(r.report.start);
    EXPECT_TRUE(r.report.end);
    EXPECT_NEAR(r.report.start_speed_mps, 0.3, 1e-3);
    const Trajectory& t = *r.ramped;
    EXPECT_EQ(t.sample(0.0).speed_mps, 0.0);
    EXPECT_LT(std::abs(t.sample(1e-4).speed_mps), 1e-3);  // from the platform's speed, rest
    EXPECT_LT(std::abs(t.sample(t.duration_s() - 1e-4).speed_mps), 1e-3);  // to rest
    EXPECT_GT(t.duration_s(), r.original->duration_s());
    EXPECT_NEAR(t.duration_s() - r.original->duration_s(), r.report.added_s, 1e-9);
    // Within 90 % of the acceleration bound (2 % for the finite differences) everywhere.
    EXPECT_LT(accel_share(t, OcpParams{}, 0.0, t.duration_s()), 0.92) << "lane " << lane_m;
    // The same path, start and end included.
    EXPECT_LT((t.sample(0.0).pose - r.original->sample(0.0).pose).norm(), 1e-12);
    EXPECT_LT((t.sample(t.duration_s()).pose - r.original->sample(r.original->duration_s()).pose).norm(),
              1e-9);
    for (double s = 0.0; s <= t.duration_s(); s += 1.3)
      EXPECT_LT(distance_to_path(*r.original, t.sample(s).pose.head<2>()), 2e-3) << s;
    // Past the ramp the original schedule, later by what the ramp lost.
    const double late_s = r.report.start_ramp_s / 2.0;
    EXPECT_NEAR(t.sample(20.0 + late_s).pose(0), r.original->sample(20.0).pose(0), 1e-6);
  }
}

TEST(RampMovingEnds, APlatformAlreadyAtTheSpeedIsNotRampedAtTheStart) {
  const Ramped r = ramp(at_speed_csv(0.3, 40.0, 0.0), "moving.csv", 0.3);
  EXPECT_FALSE(r.report.start);
  EXPECT_TRUE(r.report.end);
  EXPECT_NEAR(r.ramped->sample(1e-4).speed_mps, 0.3, 1e-3);
  // Moving at half the speed: a ramp from there, half as long as from rest.
  const Ramped half = ramp(at_speed_csv(0.3, 40.0, 0.0), "half.csv", 0.15);
  const Ramped rest = ramp(at_speed_csv(0.3, 40.0, 0.0), "rest.csv", 0.0);
  EXPECT_TRUE(half.report.start);
  EXPECT_NEAR(half.ramped->sample(1e-4).speed_mps, 0.15, 1e-3);
  EXPECT_NEAR(half.report.start_ramp_s, 0.5 * rest.report.start_ramp_s, 1e-9);
}

TEST(RampMovingEnds, AReferenceFromRestToRestIsLeftAsItIs) {
  std::string err;
  auto circle = make_trajectory("circle", &err);
  ASSERT_TRUE(circle) << err;
  const Trajectory* before = circle.get();
  RampReport report;
  auto out = ramp_moving_ends(std::move(circle), Model(PlatformParams{}), OcpParams{},
                              PlatformStart{}, &report);
  EXPECT_EQ(out.get(), before);
  EXPECT_FALSE(report.ramped());
  EXPECT_EQ(ramp_text(report), "ends not ramped\n");
}

TEST(RampMovingEnds, TooShortToRampIsReportedAndLeft) {
  const Ramped r = ramp(at_speed_csv(0.3, 0.5, 0.0), "short.csv");
  EXPECT_TRUE(r.report.too_short);
  EXPECT_FALSE(r.report.start);
  ASSERT_TRUE(r.ramped);
  EXPECT_DOUBLE_EQ(r.ramped->duration_s(), r.original->duration_s());  // left as it is
  EXPECT_NE(ramp_text(r.report).find("too short"), std::string::npos);
}

// A log that stands still for 3 s before it moves and after it stops: forward only the platform
// cannot stand in RUN (its wheels stay at u_min), so the standstill is dropped and the reference
// starts where the motion does; a smooth ramp from rest (the built-ins) is motion, kept.
TEST(RampMovingEnds, AStandstillAtTheEndsIsDropped) {
  std::ostringstream o;
  o << "t,x,y\n";
  for (int i = 0; i <= 260; ++i) {
    const double t = i * 0.1, u = std::clamp((t - 3.0) / 20.0, 0.0, 1.0);
    o << t << "," << 5.0 * u * u * (3.0 - 2.0 * u) << ",0\n";
  }
  const Ramped r = ramp(o.str(), "still.csv");
  EXPECT_NEAR(r.report.lead_still_s, 3.0, 0.8);  // the first millimetre of the ramp too
  EXPECT_NEAR(r.report.trail_still_s, 3.0, 0.8);
  EXPECT_GT(r.ramped->sample(1.0).pose(0), 1e-3);
  EXPECT_NEAR(r.ramped->duration_s(), r.original->duration_s() + r.report.added_s, 1e-9);
  EXPECT_NEAR(r.ramped->sample(r.ramped->duration_s()).pose(0), 5.0, 1e-3);
  EXPECT_NE(ramp_text(r.report).find("standstill dropped"), std::string::npos);
}

// prepare_reference ramps (before the feasibility check, so a reject policy judges the ramped
// reference) and says so in the start-up report.
TEST(RampMovingEnds, PrepareReferenceRampsAndReports) {
  const std::string path = write_file("prep.csv", at_speed_csv(0.25, 80.0, 3.5));
  TrajectoryConfig tc;
  tc.name = path;
  tc.feasibility = FeasibilityPolicy::kReject;
  ReferencePrep prep;
  std::string err;
  auto r = make_reference(PlatformParams{}, OcpParams{}, tc, &prep, &err);
  std::remove(path.c_str());
  ASSERT_TRUE(r) << err;
  EXPECT_TRUE(prep.ramp.start);
  EXPECT_NE(reference_prep_text(prep, "").find("starts at 0.250 m/s"), std::string::npos)
      << reference_prep_text(prep, "");
  EXPECT_LT(std::abs(r->sample(1e-4).speed_mps), 1e-3);
}

// Prepared for a platform already at the reference's speed (a Start while it moves: the splice's
// candidate): the reference keeps moving from its first instant; the forward-only creep, which
// retimes a start from rest, leaves that start alone (its sample at exactly 0 holds at rest).
TEST(RampMovingEnds, PreparedForAMovingPlatformTheStartStaysAtSpeed) {
  const std::string path = write_file("moving_prep.csv", at_speed_csv(0.25, 80.0, 0.0));
  std::string err;
  std::unique_ptr<Trajectory> t = load_trajectory_file(path, &err);
  std::remove(path.c_str());
  ASSERT_TRUE(t) << err;
  TrajectoryConfig tc;  // forward only, rest_ends: creep (the shipped defaults)
  ReferencePrep prep;
  PlatformStart moving;
  moving.speed_mps = 0.25;
  ASSERT_TRUE(prepare_reference(&t, PlatformParams{}, OcpParams{}, tc, &prep, &err, moving)) << err;
  EXPECT_FALSE(prep.ramp.start);
  EXPECT_FALSE(prep.creep.start) << creep_text(prep.creep);
  EXPECT_TRUE(prep.creep.end);
  EXPECT_NEAR(t->sample(1e-3).speed_mps, 0.25, 2e-3);
}

// ---- geometric paths ---------------------------------------------------------------------

std::string path_csv(const std::vector<Vec2>& pts, bool alpha = false) {
  std::ostringstream o;
  o.precision(10);
  o << (alpha ? "x,y,alpha\n" : "x,y\n");
  for (const Vec2& p : pts) {
    o << p(0) << "," << p(1);
    if (alpha) o << ",0.0";
    o << "\n";
  }
  return o.str();
}

// A straight run into a 90 degree corner of radius_m, every step_m.
std::vector<Vec2> corner(double radius_m, double step_m = 0.2) {
  std::vector<Vec2> pts;
  for (int i = 0; i < 50; ++i) pts.emplace_back(i * step_m, 0.0);
  const int n_arc = static_cast<int>(std::ceil(M_PI / 2 * radius_m / step_m));
  for (int i = 0; i < n_arc; ++i) {
    const double a = i * (M_PI / 2) / n_arc;
    pts.emplace_back(10.0 + radius_m * std::sin(a), radius_m * (1.0 - std::cos(a)));
  }
  for (int i = 0; i < 50; ++i) pts.emplace_back(10.0 + radius_m, radius_m + i * step_m);
  return pts;
}

TEST(GeometricPath, TimedAtTheCruiseSpeedAlongItsLength) {
  const std::string path = write_file("line.csv", path_csv({{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}}));
  std::string err;
  auto t = load_trajectory_file(path, &err, 0.5);
  std::remove(path.c_str());
  ASSERT_TRUE(t) << err;
  EXPECT_FALSE(t->timed());
  EXPECT_NEAR(t->duration_s(), 8.0, 1e-12);
  EXPECT_NEAR(t->sample(4.0).speed_mps, 0.5, 1e-9);
  EXPECT_NEAR(t->sample(4.0).pose(2), 0.0, 1e-9);
}

TEST(GeometricPath, ScheduledRestToRestWithinTheBounds) {
  for (double radius_m : {8.0, 3.0, 1.0}) {
    const std::string path = write_file("corner.csv", path_csv(corner(radius_m)));
    TrajectoryConfig tc;
    tc.name = path;
    tc.cruise_speed_mps = 0.3;
    ReferencePrep prep;
    std::string err;
    auto r = make_reference(PlatformParams{}, OcpParams{}, tc, &prep, &err);
    std::remove(path.c_str());
    ASSERT_TRUE(r) << err;
    std::printf("corner %.0f m: %s", radius_m, reference_prep_text(prep, "").c_str());
    EXPECT_TRUE(prep.ramp.start && prep.ramp.end);
    EXPECT_LT(std::abs(r->sample(1e-4).speed_mps), 1e-3);
    EXPECT_LT(std::abs(r->sample(r->duration_s() - 1e-4).speed_mps), 1e-3);
    double vmax = 0.0;
    for (double s = 0.0; s <= r->duration_s(); s += 0.05) vmax = std::max(vmax, r->sample(s).speed_mps);
    EXPECT_LE(vmax, 0.3 * 1.001);  // the spline through the points, not exactly the arc
    EXPECT_GT(vmax, 0.29);
    // Fitted within the wheel speed maximum and the acceleration bounds whatever the policy (warn,
    // the default): what remains is only the forward-only u_min of the tight corner.
    for (const FeasibilityViolation& v : prep.feasibility.violations)
      EXPECT_EQ(v.bound, FeasibilityBound::kSpeedMin) << feasibility_text(prep.feasibility);
  }
}

// The largest share of the reference's velocity across its heading (a skid-steer platform
// cannot move sideways), where it moves at 1 cm/s or more.
double sideways_share(const Trajectory& t) {
  double worst = 0.0;
  for (double s = 0.05; s < t.duration_s(); s += 0.05) {
    const ReferenceSample r = t.sample(s);
    const double v = r.rate.head<2>().norm();
    if (v < 0.01) continue;
    const double lateral = -r.rate(0) * std::sin(r.pose(2)) + r.rate(1) * std::cos(r.pose(2));
    worst = std::max(worst, std::abs(lateral) / v);
  }
  return worst;
}

// A path that ends in the middle of an 8 m arc: the smoothing narrows towards the pinned end, so
// the curve reaches it without a kink.
TEST(GeometricPath, APathEndingOnAnArcReachesItsEndSmoothly) {
  std::vector<Vec2> pts;
  for (int i = 0; i <= 200; ++i) pts.emplace_back(8.0 * std::sin(i * 0.05 / 8.0), 8.0 * (1.0 - std::cos(i * 0.05 / 8.0)));
  const std::string path = write_file("arc_end.csv", path_csv(pts));
  std::string err;
  auto t = load_trajectory_file(path, &err, 0.25);
  std::remove(path.c_str());
  ASSERT_TRUE(t) << err;
  EXPECT_LT(sideways_share(*t), 0.03);  // measured 2.3 %: the narrowing window near the end
  EXPECT_LT((t->sample(t->duration_s()).pose.head<2>() - pts.back()).norm(), 1e-9);
}

// A planner's polyline with a sharp corner (points every 5 cm, 90 degrees at (5, 0)): the points
// are smoothed at the heading's scale, so the reference moves where it heads (a skid-steer
// platform cannot move sideways), the ends stay where they are, and the corner is rounded by
// well under a metre.
TEST(GeometricPath, ACornerIsRoundedSoThePathMovesWhereItHeads) {
  std::vector<Vec2> pts;
  for (int i = 0; i <= 100; ++i) pts.emplace_back(0.05 * i, 0.0);
  for (int i = 1; i <= 100; ++i) pts.emplace_back(5.0, 0.05 * i);
  const std::string path = write_file("corner90.csv", path_csv(pts));
  std::string err;
  auto t = load_trajectory_file(path, &err, 0.25);
  std::remove(path.c_str());
  ASSERT_TRUE(t) << err;
  const double worst_slip = sideways_share(*t);
  double worst_cut = 0.0;
  for (double s = 0.05; s < t->duration_s(); s += 0.05) {
    const ReferenceSample r = t->sample(s);
    worst_cut = std::max(worst_cut, std::min(std::abs(r.pose(1)), std::abs(5.0 - r.pose(0))));
  }
  std::printf("corner: sideways share of the velocity %.4f, corner cut %.3f m\n", worst_slip, worst_cut);
  EXPECT_LT(worst_slip, 0.03);  // measured 1.7 %; 16 % with a 2 m cubic instead
  EXPECT_LT(worst_cut, 0.6);
  EXPECT_LT((t->sample(0.0).pose.head<2>() - Vec2(0.0, 0.0)).norm(), 1e-9);
  EXPECT_LT((t->sample(t->duration_s()).pose.head<2>() - Vec2(5.0, 5.0)).norm(), 1e-9);
}

// A planner's path repeats points (a Nav2 path often does): a repeat is dropped. A repeat with
// another heading is a turn in place, which a path cannot time: refused, naming the line.
TEST(GeometricPath, RepeatsAreDroppedTurnsInPlaceAndAZeroCruiseSpeedRefused) {
  const std::string dup =
      write_file("dup.csv", path_csv({{0, 0}, {1, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}}));
  std::string err;
  auto t = load_trajectory_file(dup, &err, 0.5);
  ASSERT_TRUE(t) << err;
  EXPECT_NEAR(t->duration_s(), 8.0, 1e-12);
  const std::string turn = write_file("turn.csv", "x,y,alpha\n0,0,0\n1,0,0\n1,0,1.5\n2,0,1.5\n3,0,1.5\n");
  EXPECT_FALSE(load_trajectory_file(turn, &err));
  EXPECT_NE(err.find(":4:"), std::string::npos) << err;
  EXPECT_NE(err.find("turn in place"), std::string::npos) << err;
  const std::string ok = write_file("ok.csv", path_csv({{0, 0}, {1, 0}, {2, 0}, {3, 0}}));
  EXPECT_FALSE(load_trajectory_file(ok, &err, 0.0));
  EXPECT_NE(err.find("cruise_speed_mps"), std::string::npos) << err;
  std::remove(dup.c_str());
  std::remove(turn.c_str());
  std::remove(ok.c_str());
}

TEST(GeometricPath, TumWithEqualTimeStampsIsAPathAndOtherwiseTimesMustIncrease) {
  const std::string flat = write_file(
      "flat.tum", "0 0 0 0 0 0 0 1\n0 1 0 0 0 0 0 1\n0 2 0 0 0 0 0 1\n0 3 0 0 0 0 0 1\n");
  std::string err;
  auto t = load_trajectory_file(flat, &err, 0.25);
  ASSERT_TRUE(t) << err;
  EXPECT_FALSE(t->timed());
  EXPECT_NEAR(t->duration_s(), 12.0, 1e-12);
  // Two equal stamps, then increasing: neither a path nor a valid trajectory.
  const std::string bad = write_file(
      "bad.tum", "0 0 0 0 0 0 0 1\n0 1 0 0 0 0 0 1\n1 2 0 0 0 0 0 1\n2 3 0 0 0 0 0 1\n");
  EXPECT_FALSE(load_trajectory_file(bad, &err));
  EXPECT_NE(err.find("does not increase"), std::string::npos) << err;
  std::remove(flat.c_str());
  std::remove(bad.c_str());
}

}  // namespace
}  // namespace skid
