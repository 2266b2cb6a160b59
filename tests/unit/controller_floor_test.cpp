// Both backends with the stages' lower wheel bound released where the reference comes to rest
// (skid/wheel_floor.hpp, docs/velocity.md): forward only, the platform follows the reference to
// rest at the end of the path instead of running on at u_min, and no command is ever below the
// floor of its stage, nor below u_min before the release.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "skid/controller.hpp"
#include "skid/wheel_floor.hpp"

namespace skid {
namespace {

std::vector<SolverBackend> backends() {
  std::vector<SolverBackend> b{SolverBackend::kRti};
#if SKID_WITH_IPOPT
  b.push_back(SolverBackend::kIpopt);
#endif
  return b;
}

class FloorBackends : public ::testing::TestWithParam<SolverBackend> {
 protected:
  // A quarter of the paper's circle, ramped from and to rest, and its controller.
  void SetUp() override {
    sp.backend = GetParam();
    CircleParams cp;
    cp.laps = 0.25;
    traj = make_circle(cp);
    std::string err;
    ctl = Controller::make(platform, ocp, sp, *traj, &err);
    ASSERT_TRUE(ctl) << err;
  }
  PlatformParams platform;
  OcpParams ocp;
  SolverParams sp;
  std::unique_ptr<Trajectory> traj;
  std::unique_ptr<Controller> ctl;
};

// The plant is the model itself, driven by each command for one stage (a perfect drive): what
// is left is the controller.
TEST_P(FloorBackends, FollowsTheReferenceToRestAndNeverBelowTheFloor) {
  const WheelFloor& floor = ctl->wheel_floor();
  ASSERT_EQ(floor.rests().size(), 1u);  // the end; the start from rest keeps u_min
  const double release_s = floor.release_begin_s(floor.rests()[0]);
  const double T = traj->duration_s();
  EXPECT_GT(release_s, T - 5.0);

  const Model model(platform);
  const double dt = ocp.stage_dt_s;
  ControllerInput in;
  in.pose = traj->sample(0.0).pose;
  in.wheel_speeds = WheelSpeeds::Zero();
  ASSERT_TRUE(ctl->initialise(in).usable());
  int below = 0;
  for (double t = 0.0; t < T + 4.0; t += dt) {
    in.time_s = t;
    const ControllerOutput out = ctl->step(in);
    ASSERT_TRUE(out.command.allFinite()) << "t=" << t;
    EXPECT_EQ(out.command_floor, floor.at(t + dt)) << "t=" << t;  // the floor of u*_1's stage
    // The backend's own plan: every stage within its floor (the bound of the NLP, not a clamp).
    const Plan& plan = ctl->solver_plan();
    for (int k = 1; k < ocp.horizon; ++k) {
      const WheelSpeeds lo = ocp.stage_lower(floor.at(t + k * dt));
      EXPECT_GE((plan.u[static_cast<size_t>(k)] - lo).minCoeff(), -1e-6) << "t=" << t << " stage " << k;
    }
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE(out.command(i), ocp.u_max(i) + 1e-12) << "t=" << t;
      if (t + dt < release_s) {
        EXPECT_GE(out.command(i), ocp.u_min(i) - 1e-12) << "t=" << t;
      }
    }
    below += out.command.maxCoeff() < ocp.u_min.minCoeff() - 1e-6;
    in.pose = model.step(ocp.integrator, in.pose, out.command, dt);
    in.wheel_speeds = out.command;
  }
  // Not vacuous: the wheels went below u_min in the release, and came to rest there.
  EXPECT_GT(below, 5);
  EXPECT_LT(in.wheel_speeds.maxCoeff(), 0.01);
  // Stopped at the end of the path, not u_min x 4 s (20 cm) beyond it.
  const Pose end = traj->sample(T).pose;
  EXPECT_LT(std::hypot(in.pose(0) - end(0), in.pose(1) - end(1)), 0.03);
}

// The async command plan carries each command's floor, sampled as the command is.
TEST_P(FloorBackends, CommandPlanCarriesTheFloorsOfItsStages) {
  // The window (3 s) across the start of the release: floors u_min first, then 0.
  const double t0 = ctl->wheel_floor().release_begin_s(ctl->wheel_floor().rests()[0]) - 1.0;
  ControllerInput in;
  in.time_s = t0;
  in.pose = traj->sample(t0).pose;
  in.wheel_speeds = ocp.u_min;
  ASSERT_TRUE(ctl->initialise(in).usable());
  CommandPlan plan;
  ctl->command_plan(100.0, &plan);
  ASSERT_GT(plan.size, 20);
  int released = 0, step_k = -1;
  for (int k = 0; k < plan.size; ++k) {
    const WheelSpeeds lo = ctl->wheel_floor().at(t0 + (k + 1) * ocp.stage_dt_s);
    EXPECT_EQ(plan.floor[static_cast<size_t>(k)], lo) << k;
    released += lo.maxCoeff() == 0.0;
    if (k > 0 && plan.floor[static_cast<size_t>(k)] != plan.floor[static_cast<size_t>(k - 1)]) step_k = k;
  }
  EXPECT_GT(released, 0);
  EXPECT_LT(released, plan.size);
  ASSERT_GT(step_k, 0);
  // Between the last u_min command and the first released one the floor is interpolated as the
  // command is: half-way, half of u_min.
  const double mid = 100.0 + (step_k - 0.5) * ocp.stage_dt_s;
  EXPECT_NEAR(plan.sample_floor(mid)(0), 0.5 * ocp.u_min(0), 1e-12);
}

// The window's feed-forward (the guess of a start-up solve, and its fallback when the solve
// fails) is the inverse kinematics clamped to each stage's bounds, as feed_forward() says
// (skid/controller.hpp): on a circle too fast for u_max, a start-up solve from a non-finite pose
// (it fails: the guess stays the fallback plan) leaves every control after u_0 equal to
// feed_forward() at its stage and inside [floor, u_max].
TEST_P(FloorBackends, FeedForwardOfTheWindowIsInsideTheBounds) {
  CircleParams cp;
  cp.laps = 0.25;
  cp.speed_mps = 0.6;  // 1.2 rad/s wheels on the straight-ish arc: beyond u_max 0.8
  const std::unique_ptr<Trajectory> fast = make_circle(cp);
  std::string err;
  const std::unique_ptr<Controller> c = Controller::make(platform, ocp, sp, *fast, &err);
  ASSERT_TRUE(c) << err;
  ControllerInput in;
  in.time_s = 0.5 * fast->duration_s();
  in.pose = Pose(std::nan(""), 0.0, 0.0);
  in.wheel_speeds = ocp.u_max;
  EXPECT_FALSE(c->initialise(in).usable());
  const Plan& p = c->fallback_plan();
  int at_u_max = 0;
  for (int k = 1; k < ocp.horizon; ++k) {
    const double t_k = in.time_s + k * ocp.stage_dt_s;
    EXPECT_EQ(p.u[k], c->feed_forward(t_k)) << "stage " << k;
    EXPECT_TRUE((p.u[k].array() <= ocp.u_max.array()).all()) << "stage " << k << ": " << p.u[k].transpose();
    EXPECT_TRUE((p.u[k].array() >= c->wheel_floor().at(t_k).array()).all()) << "stage " << k;
    at_u_max += (p.u[k].array() == ocp.u_max.array()).any();
  }
  EXPECT_GT(at_u_max, 0);  // the reference is beyond u_max there: the clamp acts
}

INSTANTIATE_TEST_SUITE_P(Backends, FloorBackends, ::testing::ValuesIn(backends()),
                         [](const ::testing::TestParamInfo<SolverBackend>& i) {
                           return std::string(i.param == SolverBackend::kRti ? "rti" : "ipopt");
                         });

}  // namespace
}  // namespace skid
