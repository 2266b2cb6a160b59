// The lower wheel-speed bound along a trajectory (skid/wheel_floor.hpp, docs/velocity.md): u_min
// while the reference moves and at the start from rest; 0 from lead_s() before the reference
// last falls below u_min on its way to a rest (a pause, the end) until it is back at u_min
// after it; then back up to u_min at half the acceleration bound.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "skid/feasibility.hpp"
#include "skid/wheel_floor.hpp"

namespace skid {
namespace {

// A straight line along x at speed v with smoothstep ramps of ramp_s: at rest for 1 s, up, held
// for 7 s, down to rest, a 4 s pause, up, held for 7 s, down, at rest for 1 s to the end.
class Profile final : public Trajectory {
 public:
  Profile(double v_mps, double ramp_s) : v_(v_mps), R_(ramp_s) {}
  ReferenceSample sample(double t) const override {
    ReferenceSample s;
    t = std::clamp(t, 0.0, duration_s());
    s.speed_mps = speed(t);
    s.rate = Vec3(s.speed_mps, 0.0, 0.0);
    return s;  // the pose does not matter here
  }
  double duration_s() const override { return 1.0 + 4.0 * R_ + 2.0 * 7.0 + 4.0 + 1.0; }
  const std::string& name() const override { return name_; }
  double pause_begin_s() const { return 1.0 + 2.0 * R_ + 7.0; }
  double pause_end_s() const { return pause_begin_s() + 4.0; }
  double speed(double t) const {
    auto ramp = [](double a, double b, double t) {
      const double u = std::clamp((t - a) / (b - a), 0.0, 1.0);
      return u * u * (3.0 - 2.0 * u);
    };
    const double p0 = pause_begin_s(), p1 = pause_end_s();
    if (t < p0) return v_ * (ramp(1.0, 1.0 + R_, t) - ramp(p0 - R_, p0, t));
    return v_ * (ramp(p1, p1 + R_, t) - ramp(p1 + R_ + 7.0, p1 + 2.0 * R_ + 7.0, t));
  }

 private:
  double v_, R_;
  std::string name_ = "profile";
};

struct Case {
  explicit Case(double ramp_s) : traj(0.25, ramp_s) {}
  PlatformParams platform;
  Model model{platform};
  OcpParams ocp;
  Profile traj;
  double mean_wheel(double t) const {
    const ReferenceSample s = traj.sample(t);
    return model.wheel_speeds(s.speed_mps, s.yaw_rate_radps).mean();
  }
  bool moving(double t) const {
    const ReferenceSample s = traj.sample(t);
    return reference_moving(model.wheel_speeds(s.speed_mps, s.yaw_rate_radps), ocp);
  }
};

class WheelFloorRamps : public ::testing::TestWithParam<double> {};

// 2 s ramps (steeper than the paper's du allows: the floor's times only) and 20 s ones (the
// reference below u_min for seconds before each rest: a fixed lead before the rest would hold
// u_min there).
TEST_P(WheelFloorRamps, ReleasedFromWhereTheReferenceFallsBelowUminUntilItIsBack) {
  const Case c(GetParam());
  const WheelFloor f(c.traj, c.model, c.ocp);
  ASSERT_EQ(f.rests().size(), 2u);
  const WheelFloor::Rest pause = f.rests()[0], end = f.rests()[1];
  const double step = 0.05, u_min = c.ocp.u_min.minCoeff();
  // The rests: the first samples where the reference is no longer moving, and moving again.
  EXPECT_FALSE(c.moving(pause.begin_s));
  EXPECT_TRUE(c.moving(pause.begin_s - step));
  EXPECT_NEAR(pause.begin_s, c.traj.pause_begin_s(), GetParam());
  EXPECT_TRUE(c.moving(pause.end_s));
  EXPECT_FALSE(c.moving(pause.end_s - step));
  EXPECT_TRUE(std::isinf(end.end_s));
  EXPECT_TRUE(std::isinf(end.rise_begin_s));
  // Released lead_s before the last sample at u_min, up to the first one at u_min after it.
  for (const WheelFloor::Rest& r : {pause, end}) {
    const double below = r.release_begin_s + f.lead_s();
    EXPECT_GE(c.mean_wheel(below), u_min);
    for (double t = below + step; t < r.begin_s; t += step) EXPECT_LT(c.mean_wheel(t), u_min) << t;
  }
  EXPECT_GE(c.mean_wheel(pause.rise_begin_s), u_min);
  EXPECT_LT(c.mean_wheel(pause.rise_begin_s - step), u_min);
  EXPECT_DOUBLE_EQ(f.lead_s(), 0.1 / 0.2);
  EXPECT_DOUBLE_EQ(f.rise_s(), 0.1 / 0.1);

  for (double t = -1.0; t <= c.traj.duration_s() + 5.0; t += 0.01) {
    const WheelSpeeds lo = f.at(t);
    const bool released = (t >= pause.release_begin_s && t <= pause.rise_begin_s) ||
                          t >= end.release_begin_s;
    if (released) {
      EXPECT_EQ(lo, WheelSpeeds::Zero()) << "t=" << t;
    } else if (t > pause.rise_begin_s && t < pause.rise_begin_s + f.rise_s()) {
      const double want = (t - pause.rise_begin_s) / f.rise_s();
      EXPECT_NEAR(lo(0), want * c.ocp.u_min(0), 1e-12) << "t=" << t;
      EXPECT_NEAR(lo(1), want * c.ocp.u_min(1), 1e-12) << "t=" << t;
    } else {
      EXPECT_EQ(lo, c.ocp.u_min) << "t=" << t;  // moving at u_min or faster, or the start
    }
    // The hazard both ways: after the first motion the floor never lies above a reference that
    // is below u_min (it would push the platform ahead of it), and it is below u_min only near
    // a rest (within lead_s + the ramp of one).
    if (t > 1.0 + GetParam() && c.mean_wheel(t) < u_min) {
      EXPECT_LE(lo.maxCoeff(), std::max(c.mean_wheel(t), 0.0) + 1e-12) << "t=" << t;
    }
    if (lo.minCoeff() < u_min) {
      const double R = GetParam(), margin = f.lead_s() + 0.05;
      const bool at_pause = t >= c.traj.pause_begin_s() - R - margin &&
                            t <= c.traj.pause_end_s() + R + f.rise_s() + 0.05;
      const bool at_end = t >= c.traj.duration_s() - 1.0 - R - margin;
      EXPECT_TRUE(at_pause || at_end) << "below u_min away from a rest at t=" << t;
    }
  }
  EXPECT_EQ(f.at(std::nan("")), c.ocp.u_min);  // an unknown time: the full bound
}

INSTANTIATE_TEST_SUITE_P(Ramps, WheelFloorRamps, ::testing::Values(2.0, 20.0));

TEST(WheelFloor, NothingToReleaseBidirectionalWithoutAPositiveUminOrWithoutARest) {
  Case c(2.0);
  c.ocp.direction = DriveDirection::kBidirectional;
  const WheelFloor bidir(c.traj, c.model, c.ocp);
  EXPECT_TRUE(bidir.rests().empty());
  for (double t : {0.0, 11.5, 14.0, 27.5, 30.0}) EXPECT_EQ(bidir.at(t), Vec2(-c.ocp.u_max)) << t;

  Case z(2.0);
  z.ocp.u_min = Vec2::Zero();
  const WheelFloor zero(z.traj, z.model, z.ocp);
  EXPECT_TRUE(zero.rests().empty());
  EXPECT_EQ(zero.at(14.0), Vec2::Zero());

  Case still(2.0);  // never moves: no rest "after the first motion", u_min throughout
  const Profile at_rest(0.0, 2.0);
  const WheelFloor none(at_rest, still.model, still.ocp);
  EXPECT_TRUE(none.rests().empty());
  EXPECT_EQ(none.at(27.5), still.ocp.u_min);

  const WheelFloor no_trajectory(c.ocp);
  EXPECT_EQ(no_trajectory.at(14.0), Vec2(-c.ocp.u_max));
}

// A reference with non-finite samples (a broken file would be refused at load; a NaN here must
// not read as "at rest" and release the floor).
class NanGap final : public Trajectory {
 public:
  ReferenceSample sample(double t) const override {
    ReferenceSample s;
    s.speed_mps = t > 5.0 && t < 6.0 ? std::nan("") : 0.25 * std::clamp(t, 0.0, 1.0);
    return s;
  }
  double duration_s() const override { return 10.0; }
  const std::string& name() const override { return name_; }

 private:
  std::string name_ = "nan-gap";
};

TEST(WheelFloor, NonFiniteSamplesAreNotRests) {
  const OcpParams ocp;
  const WheelFloor f(NanGap{}, Model(PlatformParams{}), ocp);
  EXPECT_TRUE(f.rests().empty());
  EXPECT_EQ(f.at(5.5), ocp.u_min);
}

TEST(WheelFloor, StageLowerKeepsAFloorBetweenZeroAndTheBound) {
  OcpParams ocp;
  EXPECT_EQ(ocp.stage_lower(Vec2(0.05, 0.0)), Vec2(0.05, 0.0));
  EXPECT_EQ(ocp.stage_lower(Vec2(-0.3, 0.5)), Vec2(0.0, 0.1));  // never below 0 or above u_min
  EXPECT_EQ(ocp.stage_lower(Vec2(std::nan(""), 0.0)), ocp.u_min);
  ocp.direction = DriveDirection::kBidirectional;
  EXPECT_EQ(ocp.stage_lower(Vec2(0.0, 0.0)), Vec2(-ocp.u_max));
}

}  // namespace
}  // namespace skid
