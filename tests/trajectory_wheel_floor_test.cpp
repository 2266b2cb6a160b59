// The lower wheel-speed bound along a trajectory (skid/wheel_floor.hpp, docs/velocity.md): u_min
// while the reference moves and at the start from rest, 0 from WheelFloor::kLeadS before a rest
// (a pause, the end) until the reference moves on, back to u_min at half the acceleration bound.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "skid/feasibility.hpp"
#include "skid/wheel_floor.hpp"

namespace skid {
namespace {

// A straight line along x with a given speed profile: rest [0, 1], up to v over [1, 3], held to
// 10, down to rest over [10, 12], a pause [12, 16], up over [16, 18], held to 25, down over
// [25, 27], at rest to the end (28). Smoothstep ramps, as a ramped file start does.
class Profile final : public Trajectory {
 public:
  explicit Profile(double v_mps) : v_(v_mps) {}
  ReferenceSample sample(double t) const override {
    ReferenceSample s;
    t = std::clamp(t, 0.0, duration_s());
    s.speed_mps = speed(t);
    s.rate = Vec3(s.speed_mps, 0.0, 0.0);
    return s;  // the pose does not matter here
  }
  double duration_s() const override { return 28.0; }
  const std::string& name() const override { return name_; }
  double speed(double t) const {
    auto ramp = [](double a, double b, double t) {
      const double u = std::clamp((t - a) / (b - a), 0.0, 1.0);
      return u * u * (3.0 - 2.0 * u);
    };
    if (t < 10.0) return v_ * ramp(1.0, 3.0, t);
    if (t < 16.0) return v_ * (1.0 - ramp(10.0, 12.0, t));
    if (t < 25.0) return v_ * ramp(16.0, 18.0, t);
    return v_ * (1.0 - ramp(25.0, 27.0, t));
  }

 private:
  double v_;
  std::string name_ = "profile";
};

struct Case {
  PlatformParams platform;
  Model model{platform};
  OcpParams ocp;
  Profile traj{0.25};
  bool moving(double t) const {
    const ReferenceSample s = traj.sample(t);
    return reference_moving(model.wheel_speeds(s.speed_mps, s.yaw_rate_radps), ocp);
  }
};

TEST(WheelFloor, ReleasedBeforeEachRestAfterTheFirstMotionAndRisingAfterIt) {
  Case c;
  const WheelFloor f(c.traj, c.model, c.ocp);
  ASSERT_EQ(f.rests().size(), 2u);
  const WheelFloor::Rest pause = f.rests()[0], end = f.rests()[1];
  // The rests begin at the first sample (every 0.05 s) where the reference is no longer moving.
  EXPECT_FALSE(c.moving(pause.begin_s));
  EXPECT_TRUE(c.moving(pause.begin_s - 0.05));
  EXPECT_GT(pause.begin_s, 10.0);
  EXPECT_LT(pause.begin_s, 12.0);
  EXPECT_TRUE(c.moving(pause.end_s));
  EXPECT_FALSE(c.moving(pause.end_s - 0.05));
  EXPECT_GT(pause.end_s, 16.0);
  EXPECT_LT(pause.end_s, 18.0);
  EXPECT_GT(end.begin_s, 25.0);
  EXPECT_LT(end.begin_s, 27.0);
  EXPECT_TRUE(std::isinf(end.end_s));

  const Vec2 u_min = c.ocp.u_min;
  const double rise_s = u_min.maxCoeff() / (0.5 * c.ocp.du_max.minCoeff());
  for (double t = -1.0; t <= 40.0; t += 0.01) {
    const WheelSpeeds lo = f.at(t);
    const bool released = (t >= pause.begin_s - WheelFloor::kLeadS && t <= pause.end_s) ||
                          t >= end.begin_s - WheelFloor::kLeadS;
    if (released) {
      EXPECT_EQ(lo, WheelSpeeds::Zero()) << "t=" << t;
    } else if (t > pause.end_s && t < pause.end_s + rise_s) {
      // Back up at half the acceleration bound: below the reference's own wheel speeds.
      const double want = (t - pause.end_s) / rise_s;
      EXPECT_NEAR(lo(0), want * u_min(0), 1e-12) << "t=" << t;
      EXPECT_NEAR(lo(1), want * u_min(1), 1e-12) << "t=" << t;
      const ReferenceSample s = c.traj.sample(t);
      EXPECT_LE(lo.maxCoeff(), c.model.wheel_speeds(s.speed_mps, 0.0).minCoeff() + 1e-12) << "t=" << t;
    } else {
      EXPECT_EQ(lo, u_min) << "t=" << t;  // moving, and the start from rest
    }
  }
  EXPECT_EQ(f.release_begin_s(end), end.begin_s - WheelFloor::kLeadS);
  EXPECT_EQ(f.at(std::nan("")), u_min);  // an unknown time: the full bound
}

TEST(WheelFloor, NothingToReleaseBidirectionalWithoutAPositiveUminOrWithoutARest) {
  Case c;
  c.ocp.direction = DriveDirection::kBidirectional;
  const WheelFloor bidir(c.traj, c.model, c.ocp);
  EXPECT_TRUE(bidir.rests().empty());
  for (double t : {0.0, 11.5, 14.0, 27.5, 30.0}) EXPECT_EQ(bidir.at(t), Vec2(-c.ocp.u_max)) << t;

  Case z;
  z.ocp.u_min = Vec2::Zero();
  const WheelFloor zero(z.traj, z.model, z.ocp);
  EXPECT_TRUE(zero.rests().empty());
  EXPECT_EQ(zero.at(14.0), Vec2::Zero());

  Case still;  // never moves: no rest "after the first motion", u_min throughout
  const Profile at_rest(0.0);
  const WheelFloor none(at_rest, still.model, still.ocp);
  EXPECT_TRUE(none.rests().empty());
  EXPECT_EQ(none.at(27.5), still.ocp.u_min);

  const WheelFloor no_trajectory(c.ocp);
  EXPECT_EQ(no_trajectory.at(14.0), Vec2(-c.ocp.u_max));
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
