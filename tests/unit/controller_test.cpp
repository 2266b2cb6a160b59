// Controller: bounds on every command, fallback on bad data, and tracking in a nominal closed
// loop where the plant is the controller's own model with rate-limited wheel drives.
#include <gtest/gtest.h>

#include <cmath>

#include "skid/controller.hpp"

namespace skid {
namespace {

// A circle at constant speed from t = 0 (no ramp), starting at the origin heading +x.
class TestCircle final : public Trajectory {
 public:
  TestCircle(double radius_m, double speed_mps) : r_(radius_m), v_(speed_mps) {}
  ReferenceSample sample(double t_s) const override {
    const double w = v_ / r_;
    ReferenceSample s;
    const double a = w * t_s;
    s.pose = Pose(r_ * std::sin(a), r_ * (1 - std::cos(a)), a);
    s.rate = Vec3(v_ * std::cos(a), v_ * std::sin(a), w);
    s.speed_mps = v_;
    s.yaw_rate_radps = w;
    return s;
  }
  double duration_s() const override { return 1e9; }
  const std::string& name() const override { return name_; }

 private:
  double r_, v_;
  std::string name_ = "test-circle";
};

// Plant: the controller's model, wheel speeds that follow the command within the acceleration
// bound (an ideal version of the low-level wheel-speed loop).
struct NominalPlant {
  const Model& model;
  Pose x = Pose::Zero();
  WheelSpeeds u = WheelSpeeds::Zero();
  void advance(const WheelSpeeds& cmd, double h_s, double accel_radps2) {
    const WheelSpeeds du = (cmd - u).cwiseMax(-accel_radps2 * h_s).cwiseMin(accel_radps2 * h_s);
    u += du;
    const int sub = 10;
    for (int i = 0; i < sub; ++i) x = model.step(Integrator::kRk4, x, u, h_s / sub);
  }
};

struct Loop {
  TestCircle traj{6.0, 0.25};
  PlatformParams platform;
  OcpParams ocp;
  SolverParams sp = [] {  // the Hessian-mode cases are Ipopt's; rti has its own case below
    SolverParams p;
    p.backend = SolverBackend::kIpopt;
    return p;
  }();
};

void expect_command_ok(const ControllerOutput& out, const OcpParams& ocp, const WheelSpeeds& u0) {
  ASSERT_TRUE(out.command.allFinite());
  for (int i = 0; i < 2; ++i) {
    EXPECT_GE(out.command[i], ocp.u_min[i]);
    EXPECT_LE(out.command[i], ocp.u_max[i]);
    if (u0.allFinite()) {
      const double u0p = std::min(std::max(u0[i], ocp.u_min[i]), ocp.u_max[i]);
      EXPECT_GE(out.command[i], u0p + ocp.du_min[i] * ocp.stage_dt_s - 1e-12);
      EXPECT_LE(out.command[i], u0p + ocp.du_max[i] * ocp.stage_dt_s + 1e-12);
    }
  }
}

struct TrackingCase {
  HessianMode hessian;
  EffortTerm effort;
};
class Tracking : public ::testing::TestWithParam<TrackingCase> {};

// From rest at the start of a 12 m circle; after the run-in the position error is small.
TEST_P(Tracking, NominalCircleConvergesAndCommandsStayInBounds) {
  Loop L;
  L.sp.ipopt.hessian = GetParam().hessian;
  L.ocp.effort = GetParam().effort;
  std::string e;
  const auto made = Controller::make(L.platform, L.ocp, L.sp, L.traj, &e);
  ASSERT_TRUE(made) << e;
  Controller& c = *made;
  NominalPlant plant{c.model()};
  const double h = 0.04;  // 25 Hz keeps the test fast; the daemon runs at 1 kHz
  ControllerInput in;
  in.pose = plant.x;
  in.wheel_speeds = plant.u;
  const SolveSummary init = c.initialise(in);
  ASSERT_EQ(init.status, SolveStatus::kConverged) << init.BriefReport();
  double max_err_late = 0.0, sum_sq = 0.0;
  int n_late = 0;
  long fallbacks = 0;
  for (int i = 1; i <= 750; ++i) {  // 30 s
    const double t = i * h;
    in.time_s = t;
    in.pose = plant.x;
    in.wheel_speeds = plant.u;
    const ControllerOutput out = c.step(in);
    expect_command_ok(out, L.ocp, plant.u);
    fallbacks = out.fallbacks_total;
    plant.advance(out.command, h, L.ocp.du_max[0]);
    if (t > 15.0) {
      const double err = (plant.x.head<2>() - L.traj.sample(t + h).pose.head<2>()).norm();
      max_err_late = std::max(max_err_late, err);
      sum_sq += err * err;
      ++n_late;
    }
  }
  const double rms = std::sqrt(sum_sq / n_late);
  std::printf("hessian %d effort %d: late position error rms %.4f m, max %.4f m, fallbacks %ld\n",
              static_cast<int>(GetParam().hessian), static_cast<int>(GetParam().effort), rms,
              max_err_late, fallbacks);
  EXPECT_EQ(fallbacks, 0);
  // Deterministic (no noise). Measured over the four cases: max 0.015-0.018 m, RMS
  // 0.0056-0.0068 m; bounds 1.4x the largest.
  EXPECT_LT(max_err_late, 0.025);
  EXPECT_LT(rms, 0.0095);
}

INSTANTIATE_TEST_SUITE_P(
    All, Tracking,
    ::testing::Values(TrackingCase{HessianMode::kLimitedMemory, EffortTerm::kAbsolute},
                      TrackingCase{HessianMode::kExact, EffortTerm::kAbsolute},
                      TrackingCase{HessianMode::kGaussNewton, EffortTerm::kAbsolute},
                      TrackingCase{HessianMode::kExact, EffortTerm::kDeviation}));

TEST(Controller, NanMeasurementFallsBackToTheShiftedPlanAndRecovers) {
  Loop L;
  L.sp.ipopt.hessian = HessianMode::kExact;
  const auto made = Controller::make(L.platform, L.ocp, L.sp, L.traj, nullptr);
  ASSERT_TRUE(made);
  Controller& c = *made;
  NominalPlant plant{c.model()};
  ControllerInput in;
  in.pose = plant.x;
  in.wheel_speeds = plant.u;
  ASSERT_TRUE(c.initialise(in).usable());
  const double h = 0.01;
  WheelSpeeds prev_cmd = WheelSpeeds::Zero();
  for (int i = 1; i <= 60; ++i) {
    in.time_s = i * h;
    in.pose = plant.x;
    in.wheel_speeds = plant.u;
    const bool inject = i == 30 || i == 31;
    if (i == 30) in.pose[0] = std::nan("");
    if (i == 31) in.wheel_speeds[1] = std::numeric_limits<double>::infinity();
    const ControllerOutput out = c.step(in);
    expect_command_ok(out, L.ocp, in.wheel_speeds);
    if (inject) {
      EXPECT_TRUE(out.fallback);
      EXPECT_EQ(out.solve.status, SolveStatus::kNonFinite);
      EXPECT_EQ(out.consecutive_fallbacks, i - 29);
      EXPECT_EQ(out.fallbacks_total, i - 29);
      // Within one stage of acceleration of the previous command (wheel speeds unknown at 31).
      EXPECT_LE((out.command - prev_cmd).lpNorm<Eigen::Infinity>(),
                L.ocp.du_max[0] * L.ocp.stage_dt_s + 1e-12);
    } else {
      EXPECT_FALSE(out.fallback) << i;
      EXPECT_EQ(out.consecutive_fallbacks, 0);
      EXPECT_EQ(out.fallbacks_total, i > 31 ? 2 : 0);
    }
    EXPECT_TRUE(c.fallback_plan().all_finite());
    prev_cmd = out.command;
    plant.advance(out.command, h, L.ocp.du_max[0]);
  }
}

// The rate clamp on the command, with the rti backend: a failed cycle answers from the fallback
// plan, whose u_1 was planned from other wheel speeds; the command still moves at most one stage
// of acceleration from the measured speeds (here 0.3 rad/s away from the plan).
TEST(Controller, FallbackCommandIsWithinOneStageOfAccelerationFromTheMeasurement) {
  Loop L;
  L.sp.backend = SolverBackend::kRti;
  std::string e;
  const auto made = Controller::make(L.platform, L.ocp, L.sp, L.traj, &e);
  ASSERT_TRUE(made) << e;
  Controller& c = *made;
  ControllerInput in;
  in.pose = Pose::Zero();
  in.wheel_speeds = c.feed_forward(0.0);
  ASSERT_TRUE(c.initialise(in).usable());
  in.time_s = 0.01;
  in.pose[0] = std::nan("");  // the solve fails: the shifted fallback plan answers
  const WheelSpeeds measured = c.feed_forward(0.0) + WheelSpeeds(0.3, -0.3);
  in.wheel_speeds = measured;
  const ControllerOutput out = c.step(in);
  ASSERT_TRUE(out.fallback);
  const double reach = L.ocp.du_max[0] * L.ocp.stage_dt_s;
  const WheelSpeeds m = measured.cwiseMax(L.ocp.u_min).cwiseMin(L.ocp.u_max);
  // The plan's u_1 is near the feed-forward, 0.3 rad/s away: the clamp puts the command exactly
  // one stage of acceleration from the measurement, towards the plan.
  EXPECT_NEAR(out.command[0], m[0] - reach, 1e-12);
  EXPECT_NEAR(out.command[1], m[1] + reach, 1e-12);
}

// A heading measured wrapped (alpha - 2 pi) gives the same command as the continuous one.
TEST(Controller, WrappedHeadingIsUnwrappedNearTheReference) {
  Loop L;
  L.sp.ipopt.hessian = HessianMode::kExact;
  const auto ma = Controller::make(L.platform, L.ocp, L.sp, L.traj, nullptr);
  const auto mb = Controller::make(L.platform, L.ocp, L.sp, L.traj, nullptr);
  ASSERT_TRUE(ma && mb);
  Controller &a = *ma, &b = *mb;
  const double t0 = 0.75 * 2 * M_PI * 6.0 / 0.25;  // three quarters of a lap: alpha = 3 pi / 2
  ControllerInput in;
  in.time_s = t0;
  in.pose = L.traj.sample(t0).pose + Pose(0.05, -0.05, 0.02);
  in.wheel_speeds = a.feed_forward(t0);
  ControllerInput wrapped = in;
  wrapped.pose[2] = wrap_angle(in.pose[2]);
  ASSERT_GT(std::abs(wrapped.pose[2] - in.pose[2]), 6.0);
  ASSERT_TRUE(a.initialise(in).usable());
  ASSERT_TRUE(b.initialise(wrapped).usable());
  in.time_s = wrapped.time_s = t0 + 0.01;
  const ControllerOutput oa = a.step(in), ob = b.step(wrapped);
  EXPECT_LT((oa.command - ob.command).norm(), 1e-6);
  // One interior-point step need not reach x_0 = x0 exactly (fraction to the boundary).
  EXPECT_NEAR(b.fallback_plan().x[0][2], in.pose[2], 1e-3);
}

// The trajectory clock as the reference window sees it (docs/safety.md, "Recovery and the
// trajectory clock"): the time is the integral of a rate that grows linearly to 1 and then stays
// there; rate 1 is time itself.
TEST(Controller, ClockRateIsTheIntegralOfTheRampingRate) {
  const ClockRate with_time;
  EXPECT_EQ(with_time.elapsed_s(1.5), 1.5);
  EXPECT_EQ(with_time.rate_after(1.5), 1.0);
  const ClockRate ramp{0.25, 0.5};  // at 1 after 1.5 s
  EXPECT_NEAR(ramp.elapsed_s(1.0), 0.25 * 1.0 + 0.5 * 0.5 * 1.0, 1e-12);
  EXPECT_NEAR(ramp.rate_after(1.0), 0.75, 1e-12);
  EXPECT_NEAR(ramp.elapsed_s(3.0), 0.25 * 1.5 + 0.5 * 0.5 * 1.5 * 1.5 + 1.5, 1e-12);
  EXPECT_EQ(ramp.rate_after(3.0), 1.0);
  const ClockRate steady{0.5, 0.0};
  EXPECT_NEAR(steady.elapsed_s(2.0), 1.0, 1e-12);
  EXPECT_EQ(steady.rate_after(2.0), 0.5);
}

// On a clock at half rate the plan follows the path at half its speed: its last stage is near
// where the clock takes the reference by then, far from where the schedule would.
TEST(Controller, PlanFollowsTheReferenceAtTheClocksRate) {
  Loop L;
  const auto c = Controller::make(L.platform, L.ocp, L.sp, L.traj, nullptr);
  ASSERT_TRUE(c);
  const double t0 = 5.0;
  ControllerInput in;
  in.time_s = t0;
  in.clock = ClockRate{0.5, 0.0};
  in.pose = L.traj.sample(t0).pose;
  in.wheel_speeds = 0.5 * c->feed_forward(t0);
  ASSERT_TRUE(c->initialise(in).usable());
  const int N = L.ocp.horizon;
  const Pose end = c->fallback_plan().x[N];
  const Pose on_clock = L.traj.sample(t0 + 0.5 * N * L.ocp.stage_dt_s).pose;
  const Pose on_schedule = L.traj.sample(t0 + N * L.ocp.stage_dt_s).pose;
  EXPECT_LT((end.head<2>() - on_clock.head<2>()).norm(), 0.02);
  EXPECT_GT((end.head<2>() - on_schedule.head<2>()).norm(), 0.1);
}

// (An invalid controller cannot be made, so there is none to step.)
TEST(Controller, InvalidSettingsAreReported) {
  Loop L;
  L.ocp.u_max[1] = 0.0;  // below u_min
  std::string e;
  EXPECT_EQ(Controller::make(L.platform, L.ocp, L.sp, L.traj, &e), nullptr);
  EXPECT_NE(e.find("ocp.u_max[1]"), std::string::npos) << e;
}

// Both backends are reachable from a binary that links the controller.
TEST(Controller, MakesEitherBackend) {
  Loop L;
  for (SolverBackend b : {SolverBackend::kIpopt, SolverBackend::kRti}) {
    L.sp.backend = b;
    std::string e;
    const auto c = Controller::make(L.platform, L.ocp, L.sp, L.traj, &e);
    EXPECT_TRUE(c) << e;
    std::string e2;
    auto s = make_solver(Model(L.platform), L.ocp, L.sp, &e2);
    ASSERT_TRUE(s) << e2;
    EXPECT_STREQ(s->name(), b == SolverBackend::kIpopt ? "ipopt" : "rti");
  }
}

TEST(Controller, FeedForwardIsTheClampedInverseKinematics) {
  Loop L;
  const auto mc = Controller::make(L.platform, L.ocp, L.sp, L.traj, nullptr);
  ASSERT_TRUE(mc);
  const Controller& c = *mc;
  const WheelSpeeds u = c.feed_forward(3.0);
  const Vec2 tw = c.model().twist(u);
  EXPECT_NEAR(tw[0], 0.25, 1e-12);
  EXPECT_NEAR(tw[1], 0.25 / 6.0, 1e-12);
  TestCircle fast(6.0, 2.0);  // beyond u_max: clamped
  const auto f = Controller::make(L.platform, L.ocp, L.sp, fast, nullptr);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->feed_forward(0.0), L.ocp.u_max);
}

// The window's feed-forward excess over the wheel bounds with the current slip: 0 on a circle
// the nominal model drives; on the same circle (held speed) with an ICR expansion that puts the
// inner wheel below u_min forward only, the excess is the inner wheel's shortfall.
TEST(Controller, ReportsAReferenceTheSlipMakesUndrivable) {
  Loop L;
  L.sp.backend = SolverBackend::kRti;
  TestCircle tight(2.0, 0.2);  // nominal inner wheel (0.2 - 0.95 * 0.1) / 0.5 = 0.21 rad/s
  const auto mc = Controller::make(L.platform, L.ocp, L.sp, tight, nullptr);
  ASSERT_TRUE(mc);
  ControllerInput in;
  in.time_s = 1.0;
  in.pose = tight.sample(1.0).pose;
  in.wheel_speeds = mc->feed_forward(1.0);
  mc->initialise(in);
  EXPECT_EQ(mc->step(in).ff_excess_rad_s, 0.0);
  in.slip.icr_expansion = 2.0;  // inner wheel (0.2 - 0.95 * 2 * 0.1) / 0.5 = 0.02 < u_min 0.1
  const ControllerOutput out = mc->step(in);
  // The inner wheel's shortfall at the reference's speed (as the load-time check measures it).
  EXPECT_NEAR(out.ff_excess_rad_s, 0.1 - (0.2 - 0.95 * 2.0 * 0.1) / 0.5, 1e-9);
  // The command itself stays in the bounds.
  EXPECT_GE(out.command.minCoeff(), L.ocp.u_min.minCoeff());
}

// Bidirectional, the async command plan keeps a reversing plan's negative wheel speeds (it is
// clamped to [-u_max, u_max], not to the forward-only [u_min, u_max]).
TEST(Controller, CommandPlanKeepsReversingWheelSpeedsBidirectional) {
  Loop L;
  L.sp.backend = SolverBackend::kRti;
  L.ocp.direction = DriveDirection::kBidirectional;
  const auto mc = Controller::make(L.platform, L.ocp, L.sp, L.traj, nullptr);
  ASSERT_TRUE(mc);
  Plan p = mc->fallback_plan();
  for (auto& u : p.u) u = WheelSpeeds(-0.3, -0.5);
  mc->adopt(p, 0.0);
  CommandPlan cp;
  mc->command_plan(0.0, &cp);
  ASSERT_GT(cp.size, 0);
  EXPECT_EQ(cp.sample(0.05), WheelSpeeds(-0.3, -0.5));
  for (auto& u : p.u) u = WheelSpeeds(-2.0, 0.05);
  mc->adopt(p, 0.0);
  mc->command_plan(0.0, &cp);
  EXPECT_EQ(cp.sample(0.05), WheelSpeeds(-L.ocp.u_max[0], 0.05));
}

}  // namespace
}  // namespace skid
