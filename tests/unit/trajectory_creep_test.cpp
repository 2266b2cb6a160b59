// trajectory.rest_ends: creep (docs/rescale.md, "Starting and stopping forward only"): a
// forward-only reference that leaves rest (or comes to rest) slower than the platform can drive
// is retimed there. The hazards asserted: the retimed reference is the same path (no pose off
// the original's), starts where the original starts, never asks a wheel for more than the
// acceleration bound, and holds both wheels at or above u_min from the end of its start ramp
// to the start of its stop ramp; the middle is the original's schedule, shifted.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <unistd.h>

#include "skid/reference.hpp"

namespace skid {
namespace {

struct Prepared {
  std::unique_ptr<Trajectory> original, retimed;
  CreepReport report;
};

Prepared creep(const std::string& name, const OcpParams& ocp = OcpParams{}) {
  std::string err;
  Prepared p;
  p.original = make_trajectory(name, &err);
  EXPECT_TRUE(p.original) << err;
  auto copy = make_trajectory(name, &err);
  if (!p.original || !copy) return p;
  p.retimed = creep_rest_ends(std::move(copy), Model(PlatformParams{}), ocp, &p.report);
  std::printf("%s: %s", name.c_str(), creep_text(p.report).c_str());
  return p;
}

// Distance from q to the original's path near original time s_hint (a dense search).
double distance_to_path(const Trajectory& original, const Vec2& q) {
  double best = 1e9;
  for (double s = 0.0; s <= original.duration_s(); s += 0.002)
    best = std::min(best, (original.sample(s).pose.head<2>() - q).norm());
  return best;
}

void expect_drivable_forward_only(const Prepared& p, const OcpParams& ocp) {
  const Model model{PlatformParams{}};
  const Trajectory& r = *p.retimed;
  const double dt = 0.01;
  const double t_start_ramp = p.report.start ? p.report.start_creep_mps / p.report.start_accel_mps2 : 0.0;
  const double t_stop_ramp = p.report.end ? r.duration_s() - p.report.end_creep_mps / p.report.end_accel_mps2
                                          : r.duration_s();
  WheelSpeeds prev = model.wheel_speeds(r.sample(0.0).speed_mps, r.sample(0.0).yaw_rate_radps);
  for (double t = dt; t <= r.duration_s(); t += dt) {
    const ReferenceSample s = r.sample(t);
    ASSERT_TRUE(s.pose.allFinite() && s.rate.allFinite()) << t;
    const WheelSpeeds u = model.wheel_speeds(s.speed_mps, s.yaw_rate_radps);
    // Accelerations within the bound (the start leaves rest at 90 % of it; 2 % for sampling).
    for (int i = 0; i < 2; ++i) {
      const double du = (u[i] - prev[i]) / dt;
      EXPECT_LE(du, 1.02 * ocp.du_max[i]) << "t " << t << " wheel " << i;
      EXPECT_GE(du, 1.02 * ocp.du_min[i]) << "t " << t << " wheel " << i;
    }
    prev = u;
    // Between the ramps, both wheels at or above u_min: no stretch the platform must run ahead.
    if (t > t_start_ramp + dt && t < t_stop_ramp - dt && (p.report.start || p.report.end)) {
      const bool in_start = p.report.start && t < p.report.start_new_join_s;
      const bool in_end = p.report.end && t > r.duration_s() - p.report.end_length_s;
      if (in_start || in_end) {
        EXPECT_GE(u.minCoeff(), ocp.u_min.minCoeff() - 1e-9) << "t " << t;
      }
    }
  }
}

TEST(Creep, CircleStartAndStopAreRetimedOntoTheSamePath) {
  const OcpParams ocp;
  const Prepared p = creep("circle", ocp);
  ASSERT_TRUE(p.retimed);
  ASSERT_TRUE(p.report.start);
  ASSERT_TRUE(p.report.end);
  // The original circle leaves rest on an 8 s ramp: the creep speed is reached well before.
  EXPECT_LT(p.report.start_new_join_s, p.report.start_join_s);
  EXPECT_GT(p.report.saved_s, 0.0);
  EXPECT_NEAR(p.retimed->duration_s(), p.original->duration_s() - p.report.saved_s, 1e-9);
  // The creep speed holds the inner wheel at 105 % of u_min on the circle's curvature.
  const Model model{PlatformParams{}};
  const WheelSpeeds at_creep = model.wheel_speeds(p.report.start_creep_mps,
                                                  p.report.start_creep_mps / 6.0);
  EXPECT_NEAR(at_creep.minCoeff(), 1.05 * ocp.u_min.minCoeff(), 1e-3);
  // Same start pose, at rest; the same end pose, at rest.
  EXPECT_LT((p.retimed->sample(0.0).pose - p.original->sample(0.0).pose).norm(), 1e-12);
  EXPECT_EQ(p.retimed->sample(0.0).speed_mps, 0.0);
  const double Tn = p.retimed->duration_s(), To = p.original->duration_s();
  EXPECT_LT((p.retimed->sample(Tn).pose.head<2>() - p.original->sample(To).pose.head<2>()).norm(), 1e-6);
  EXPECT_EQ(p.retimed->sample(Tn + 1.0).speed_mps, 0.0);
  // The middle is the original schedule, earlier by the start's saving.
  const double shift = p.report.start_join_s - p.report.start_new_join_s;
  for (double t = p.report.start_new_join_s + 0.5; t < p.report.end_join_s - shift; t += 7.3) {
    EXPECT_LT((p.retimed->sample(t).pose - p.original->sample(t + shift).pose).norm(), 1e-12) << t;
  }
  // Every retimed pose lies on the original path (the ends sampled densely).
  for (double t = 0.0; t <= p.report.start_new_join_s + 0.2; t += 0.05)
    EXPECT_LT(distance_to_path(*p.original, p.retimed->sample(t).pose.head<2>()), 2e-3) << t;
  for (double t = Tn - p.report.end_length_s - 0.2; t <= Tn; t += 0.05)
    EXPECT_LT(distance_to_path(*p.original, p.retimed->sample(t).pose.head<2>()), 2e-3) << t;
  expect_drivable_forward_only(p, ocp);
}

TEST(Creep, PositionIsContinuousAndTheSpeedIsItsDerivative) {
  for (const char* name : {"circle", "lemniscate"}) {
    const Prepared p = creep(name);
    ASSERT_TRUE(p.retimed && p.report.start) << name;
    const Trajectory& r = *p.retimed;
    const double h = 1e-3;
    for (double t = h; t < r.duration_s() - h; t += (t < 5.0 || t > r.duration_s() - 5.0) ? 0.013 : 1.7) {
      const ReferenceSample a = r.sample(t - h), b = r.sample(t + h), m = r.sample(t);
      const Vec2 numeric = (b.pose.head<2>() - a.pose.head<2>()) / (2 * h);
      EXPECT_NEAR(numeric.norm(), m.speed_mps, 2e-3) << name << " t " << t;
      EXPECT_NEAR(numeric.x(), m.rate.x(), 2e-3) << name << " t " << t;
      EXPECT_NEAR(numeric.y(), m.rate.y(), 2e-3) << name << " t " << t;
    }
  }
}

// A logged start from rest (CSV t,x,y: standstill rows, then a ramp), 30 degrees to the x axis.
TEST(Creep, RampedStartFileIsRetimed) {
  char path[] = "/tmp/skid_creep_XXXXXX.csv";
  const int fd = mkstemps(path, 4);
  ASSERT_GE(fd, 0);
  close(fd);
  {
    std::ofstream out(path);
    out.precision(12);  // a clean path: the heading near rest is not the subject here
    out << "t,x,y\n";
    const double dir = 30.0 * M_PI / 180.0, v = 0.25, ramp = 10.0, cruise = 20.0;
    double s = 0.0;
    for (int k = 0; k <= 420; ++k) {
      const double t = 0.1 * k;
      double speed = 0.0;
      const double tm = t - 2.0;  // 2 s at rest first
      if (tm > 0.0 && tm < ramp) speed = v * 0.5 * (1 - std::cos(M_PI * tm / ramp));
      else if (tm >= ramp && tm < ramp + cruise) speed = v;
      else if (tm >= ramp + cruise && tm < 2 * ramp + cruise)
        speed = v * 0.5 * (1 + std::cos(M_PI * (tm - ramp - cruise) / ramp));
      out << t << "," << s * std::cos(dir) << "," << s * std::sin(dir) << "\n";
      s += 0.1 * speed;
    }
  }
  const OcpParams ocp;
  const Prepared p = creep(path, ocp);
  std::remove(path);
  ASSERT_TRUE(p.retimed);
  EXPECT_TRUE(p.report.start);
  EXPECT_TRUE(p.report.end);
  // Straight: the creep speed puts both wheels at 105 % of u_min.
  EXPECT_NEAR(p.report.start_creep_mps, 1.05 * ocp.u_min.minCoeff() * PlatformParams{}.wheel_radius_m, 1e-3);
  // Heading at rest is the direction of the motion that follows.
  EXPECT_NEAR(p.retimed->sample(0.0).pose(2), 30.0 * M_PI / 180.0, 1e-3);
  expect_drivable_forward_only(p, ocp);
}

TEST(Creep, BidirectionalAndZeroUMinAreLeftAsTheyAre) {
  OcpParams bidi;
  bidi.direction = DriveDirection::kBidirectional;
  OcpParams zero;
  zero.u_min = Vec2::Zero();
  for (const OcpParams& ocp : {bidi, zero}) {
    std::string err;
    auto t = make_trajectory("circle", &err);
    const Trajectory* before = t.get();
    CreepReport rep;
    auto r = creep_rest_ends(std::move(t), Model(PlatformParams{}), ocp, &rep);
    EXPECT_EQ(r.get(), before);
    EXPECT_FALSE(rep.retimed());
    EXPECT_EQ(creep_text(rep), "ends not retimed\n");
  }
}

// prepare_reference applies it by default (trajectory.rest_ends: creep) and reports it; keep
// leaves the reference as it is.
TEST(Creep, PrepareReferenceAppliesTheConfiguredPolicy) {
  for (RestEnds policy : {RestEnds::kCreep, RestEnds::kKeep}) {
    TrajectoryConfig tc;
    tc.name = "lemniscate";
    tc.rest_ends = policy;
    ReferencePrep prep;
    std::string err;
    auto r = make_reference(PlatformParams{}, OcpParams{}, tc, &prep, &err);
    ASSERT_TRUE(r) << err;
    EXPECT_EQ(prep.creep.retimed(), policy == RestEnds::kCreep);
    const std::string text = reference_prep_text(prep, "  ");
    if (policy == RestEnds::kCreep) {
      EXPECT_NE(text.find("  start: from rest at"), std::string::npos) << text;
      EXPECT_NE(text.find("shorter in all"), std::string::npos) << text;
    } else {
      EXPECT_EQ(text, "");
    }
    // The retimed reference is still feasible (the check of the result).
    EXPECT_TRUE(prep.feasibility.feasible()) << feasibility_text(prep.feasibility);
  }
}

}  // namespace
}  // namespace skid
