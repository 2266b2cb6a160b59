// The daemon's modes and newest-sample buffers (DaemonCore), in simulated time: start-up, stall,
// wheel-speed and pose timeouts, deceleration within the bound, recovery, end of trajectory, stop.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "core.hpp"
#include "skid/config.hpp"

namespace skid {
namespace {

constexpr double kRate = 100.0;  // control rate of these tests (fewer solver calls than 1 kHz)
constexpr double kDt = 1.0 / kRate;

class CoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    CircleParams cp;
    cp.laps = 0.02;  // a short arc: ~ 6 s including the ramps
    cp.ramp_s = 1.5;
    traj_ = make_circle(cp);
    safety_.control_rate_hz = kRate;
    safety_.pose_timeout_s = 0.25;
    safety_.odometry_limit_s = 0.5;
    safety_.wheel_timeout_s = 0.05;
    safety_.recovery_hold_s = 0.3;
    safety_.decel_rad_s2 = 0.2;
    core_ = std::make_unique<DaemonCore>(cfg_.platform, cfg_.ocp, cfg_.solver, cfg_.estimator,
                                         safety_, *traj_);
    std::string err;
    ASSERT_TRUE(core_->ok(&err)) << err;
  }

  // Perfect sensors on the reference: the pose of the reference at the core's trajectory time,
  // its feed-forward wheel speeds on all four wheels.
  void feed(bool pose, bool wheels) {
    const double tr = core_->trajectory_time_s();
    const ReferenceSample ref = traj_->sample(tr);
    const WheelSpeeds u = Model(cfg_.platform).wheel_speeds(ref.speed_mps, ref.yaw_rate_radps);
    if (wheels) core_->on_wheels(now_, {u(1), u(0), u(0), u(1)}, wheel_seq_++);
    if (pose && pose_phase_++ % 5 == 0) core_->on_pose(now_, now_, ref.pose, pose_seq_++);
  }
  CycleResult step(bool pose = true, bool wheels = true) {
    feed(pose, wheels);
    const CycleResult r = core_->cycle(now_);
    now_ += kDt;
    return r;
  }
  void start() {
    for (int i = 0; i < 20 && core_->state() != State::kRun; ++i) step();
    ASSERT_EQ(core_->state(), State::kRun);
  }

  SkidConfig cfg_;
  SafetyParams safety_;
  std::unique_ptr<Trajectory> traj_;
  std::unique_ptr<DaemonCore> core_;
  double now_ = 10.0;
  uint32_t wheel_seq_ = 0, pose_seq_ = 0;
  int pose_phase_ = 0;
};

TEST_F(CoreTest, WaitsForBothStreamsThenInitialisesAndRuns) {
  for (int i = 0; i < 10; ++i) {
    const CycleResult r = step(/*pose=*/false, /*wheels=*/true);
    EXPECT_EQ(r.state, State::kWaitData);
    EXPECT_EQ(wire_mode(r.state), protocol::CommandMode::kHold);
    EXPECT_EQ(r.command.norm(), 0.0);
    EXPECT_FALSE(r.initialised);
  }
  const CycleResult r = step();
  EXPECT_TRUE(r.initialised);
  EXPECT_TRUE(r.solve.usable()) << r.solve.BriefReport();
  EXPECT_EQ(r.state, State::kRun);
  ASSERT_TRUE(r.mode_changed);
  EXPECT_STREQ(r.change.reason, "started");
  EXPECT_EQ(r.trajectory_time_s, 0.0);
  const CycleResult r2 = step();
  EXPECT_EQ(r2.trajectory_time_s, 0.0) << "the first RUN command is trajectory time 0";
  EXPECT_EQ(wire_mode(r2.state), protocol::CommandMode::kRun);
  for (int i = 0; i < 2; ++i) {
    EXPECT_GE(r2.command(i), cfg_.ocp.u_min(i) - 1e-9);
    EXPECT_LE(r2.command(i), cfg_.ocp.u_max(i) + 1e-9);
  }
  const CycleResult r3 = step();
  EXPECT_NEAR(r3.trajectory_time_s, kDt, 1e-9);
}

TEST_F(CoreTest, AfterAStallTheNextCycleUsesTheNewestSampleNotTheBacklog) {
  start();
  const long before = core_->counters().wheel_backlog_dropped;
  // 100 samples queued while the loop was stalled; each one newer than the last.
  for (int i = 0; i < 100; ++i) core_->on_wheels(now_ - 0.1 + 0.001 * i, {0.3, 0.3, 0.3, 0.3}, 5000 + i);
  const CycleResult r = core_->cycle(now_);
  EXPECT_EQ(r.wheel_seq, 5099u);
  EXPECT_EQ(core_->counters().wheel_backlog_dropped - before, 99);
  EXPECT_EQ(r.state, State::kRun);
}

TEST_F(CoreTest, StaleWheelSpeedsStopAtOnce) {
  start();
  step();
  const double last_wheels = now_ - kDt;
  CycleResult r;
  int n = 0;
  do {
    r = step(/*pose=*/true, /*wheels=*/false);
    ++n;
  } while (r.state == State::kRun && n < 100);
  EXPECT_EQ(r.state, State::kStop);
  EXPECT_STREQ(r.change.reason, "wheel_speeds_timeout");
  EXPECT_EQ(r.command.norm(), 0.0);
  EXPECT_EQ(wire_mode(r.state), protocol::CommandMode::kStop);
  // Within the timeout plus one cycle of the last sample.
  EXPECT_LE(r.change.time_s - last_wheels, safety_.wheel_timeout_s + kDt + 1e-9);
  EXPECT_GT(r.change.time_s - last_wheels, safety_.wheel_timeout_s - 1e-9);
}

TEST_F(CoreTest, StalePoseRunsOnOdometryThenDeceleratesWithinTheBoundToStop) {
  start();
  for (int i = 0; i < 300; ++i) step();  // up to speed
  const double last_pose = now_ - kDt;
  WheelSpeeds prev = step().command;
  bool saw_odometry = false, saw_decel = false;
  double decel_start = -1.0;
  CycleResult r;
  for (int i = 0; i < 2000; ++i) {
    r = step(/*pose=*/false, /*wheels=*/true);
    if (r.state == State::kRun && r.on_odometry) saw_odometry = true;
    if (r.state == State::kDecel) {
      if (!saw_decel) decel_start = r.change.time_s;
      saw_decel = true;
      EXPECT_LE((r.command - prev).cwiseAbs().maxCoeff(), safety_.decel_rad_s2 * kDt + 1e-12);
      EXPECT_EQ(wire_mode(r.state), protocol::CommandMode::kRun);
    }
    prev = r.command;
    if (r.state == State::kStop) break;
  }
  EXPECT_TRUE(saw_odometry);
  ASSERT_TRUE(saw_decel);
  // Poses come every 5th cycle, so the newest one is up to 5 cycles older than last_pose.
  EXPECT_NEAR(decel_start - last_pose, safety_.pose_timeout_s + safety_.odometry_limit_s, 5 * kDt);
  EXPECT_EQ(r.state, State::kStop);
  EXPECT_EQ(r.command.norm(), 0.0);
  const auto& changes = core_->mode_changes();
  ASSERT_GE(changes.size(), 3u);
  EXPECT_STREQ(changes[1].reason, "pose_timeout");
  EXPECT_STREQ(changes[2].reason, "decelerated");
  EXPECT_GT(core_->counters().odometry_cycles, 0);
}

TEST_F(CoreTest, RecoversAfterTheHoldTimeWhenDataReturns) {
  start();
  for (int i = 0; i < 20; ++i) step(true, false);  // wheel speeds lost: STOP
  ASSERT_EQ(core_->state(), State::kStop);
  const double back = now_;
  CycleResult r;
  int n = 0;
  do {
    r = step();
    ++n;
  } while (r.state != State::kRun && n < 200);
  ASSERT_EQ(r.state, State::kRun);
  EXPECT_STREQ(r.change.reason, "recovered");
  EXPECT_TRUE(r.initialised);
  EXPECT_GE(r.change.time_s - back, safety_.recovery_hold_s - 1e-9);
  EXPECT_LE(r.change.time_s - back, safety_.recovery_hold_s + 0.25 + 2 * kDt);  // + first fresh pose
  EXPECT_EQ(core_->counters().init_solves, 2);
}

TEST_F(CoreTest, EndOfTrajectoryDeceleratesAndFinishes) {
  start();
  CycleResult r;
  const int max_steps = static_cast<int>((traj_->duration_s() + 10.0) * kRate);
  for (int i = 0; i < max_steps && r.state != State::kFinished; ++i) r = step();
  ASSERT_EQ(r.state, State::kFinished);
  EXPECT_GE(core_->trajectory_time_s(), traj_->duration_s());
  const auto& changes = core_->mode_changes();
  ASSERT_EQ(changes.size(), 3u);
  EXPECT_STREQ(changes[1].reason, "end_of_trajectory");
  EXPECT_STREQ(changes[2].reason, "trajectory_complete");
  for (int i = 0; i < 50; ++i) {
    r = step();
    EXPECT_EQ(r.state, State::kFinished) << "no restart after the end";
    EXPECT_EQ(r.command.norm(), 0.0);
  }
}

TEST_F(CoreTest, StopRequestSticksEvenWithFreshData) {
  start();
  step();
  core_->request_stop(now_, "signal");
  for (int i = 0; i < 100; ++i) {
    const CycleResult r = step();
    EXPECT_EQ(r.state, State::kStop);
    EXPECT_EQ(r.command.norm(), 0.0);
  }
  EXPECT_STREQ(core_->mode_changes().back().reason, "signal");
}

TEST_F(CoreTest, NonFiniteSamplesNeverReachTheEstimator) {
  const double nan = std::nan("");
  core_->on_pose(now_, now_, Pose(nan, 0, 0), 1);
  core_->on_wheels(now_, {nan, 0.0, 0.0, 0.0}, 1);
  EXPECT_EQ(core_->counters().pose_samples, 0);
  EXPECT_EQ(core_->counters().wheel_samples, 0);
  EXPECT_EQ(core_->cycle(now_).state, State::kWaitData);
}

TEST_F(CoreTest, FailedCyclesUseTheFallbackPlanAndAfterKInARowDecelerate) {
  start();
  for (int i = 0; i < 100; ++i) step();
  // Absurd wheel speeds (the decoder's limits would reject them): the odometry runs away and
  // every solve fails (non-finite or failed), standing for any input the solver cannot use.
  CycleResult r;
  int fallbacks = 0, n = 0;
  while (n < 200) {
    core_->on_wheels(now_, {1.7e308, 1.7e308, 1.7e308, 1.7e308}, wheel_seq_++);
    r = core_->cycle(now_);
    now_ += kDt;
    ++n;
    if (r.state != State::kRun) break;
    if (n >= 2) {
      EXPECT_TRUE(r.fallback) << n;  // the first sample still averages with a sane one
    }
    fallbacks += r.fallback;
    EXPECT_TRUE(std::isfinite(r.command(0)) && std::isfinite(r.command(1)));
  }
  ASSERT_EQ(r.state, State::kDecel);
  EXPECT_STREQ(r.change.reason, "consecutive_failures");
  EXPECT_EQ(fallbacks + 1, safety_.max_consecutive_failures) << "DECEL on the K-th failure in a row";
}

TEST(SafetyParams, ValidatesEachField) {
  SafetyParams p;
  std::string err;
  EXPECT_TRUE(p.IsValid(&err)) << err;
  p.wheel_timeout_s = 0.0;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("wheel_timeout_s"), std::string::npos);
  p = SafetyParams();
  p.max_consecutive_failures = 0;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("max_consecutive_failures"), std::string::npos);
}

}  // namespace
}  // namespace skid
