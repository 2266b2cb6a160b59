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
    for (int i = 0; i < 2; ++i) {
      EXPECT_GE(out.command(i), out.command_floor(i) - 1e-12) << "t=" << t;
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
  const double t0 = traj->duration_s() - 2.0;  // the window reaches into the release
  ControllerInput in;
  in.time_s = t0;
  in.pose = traj->sample(t0).pose;
  in.wheel_speeds = ocp.u_min;
  ASSERT_TRUE(ctl->initialise(in).usable());
  CommandPlan plan;
  ctl->command_plan(100.0, &plan);
  ASSERT_GT(plan.size, 20);
  bool released = false;
  for (int k = 0; k < plan.size; ++k) {
    const WheelSpeeds lo = ctl->wheel_floor().at(t0 + (k + 1) * ocp.stage_dt_s);
    EXPECT_EQ(plan.floor[static_cast<size_t>(k)], lo) << k;
    EXPECT_GE(plan.u[static_cast<size_t>(k)].minCoeff(), lo.minCoeff() - 1e-12) << k;
    released |= lo.maxCoeff() == 0.0;
  }
  EXPECT_TRUE(released);
  EXPECT_EQ(plan.sample_floor(100.05), 0.5 * (plan.floor[0] + plan.floor[1]));
}

INSTANTIATE_TEST_SUITE_P(Backends, FloorBackends, ::testing::ValuesIn(backends()),
                         [](const ::testing::TestParamInfo<SolverBackend>& i) {
                           return std::string(i.param == SolverBackend::kRti ? "rti" : "ipopt");
                         });

}  // namespace
}  // namespace skid
