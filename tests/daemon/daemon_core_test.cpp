// The daemon's modes and newest-sample buffers (DaemonCore), in simulated time: start-up, stall,
// wheel-speed loss in every mode, pose timeouts, the deceleration ramp, recovery, end of
// trajectory, stop, command bounds; the intake's sender-reported ages and pose-quality filter.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <cmath>
#include <memory>

#include "daemon_core/core.hpp"
#include "support/core_rig.hpp"
#include "support/daemon_feed.hpp"
#include "runtime/daemon_io.hpp"
#include "support/decel_step.hpp"
#include "skid/config.hpp"
#include "skid/wheel_floor.hpp"
#include "skid/trajectory_file.hpp"

namespace skid {
namespace {

constexpr double kRate = 100.0;  // control rate of these tests (fewer solver calls than 1 kHz)
constexpr double kDt = 1.0 / kRate;

class CoreTest : public test::CoreRig {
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
    make_core();
  }

  // Perfect sensors on the reference at the core's trajectory time (test::CoreRig).
  CycleResult step(bool pose = true, bool wheels = true) {
    return sensor_cycle(Pose::Zero(), wheels, pose);
  }
  // From the start to FINISHED on the reference: the number of DECEL cycles, each checked by
  // expect_decel_step (tests/support/decel_step.hpp).
  int decel_steps_to_the_end() {
    start();
    const int max_steps = static_cast<int>((traj_->duration_s() + 10.0) * kRate);
    WheelSpeeds prev = WheelSpeeds::Zero();
    int decel_steps = 0;
    for (int i = 0; i < max_steps; ++i) {
      const CycleResult r = step();
      if (r.state == State::kDecel) {
        expect_decel_step(prev, r.command, safety_.decel_rad_s2, kDt);
        ++decel_steps;
      }
      if (r.state == State::kFinished) break;
      prev = r.command;
    }
    return decel_steps;
  }
  // Up to the given state, at most n cycles, with the given streams.
  CycleResult run_until(State s, int n, bool pose, bool wheels) {
    CycleResult r;
    for (int i = 0; i < n; ++i) {
      r = step(pose, wheels);
      if (r.state == s) break;
    }
    return r;
  }
  void start() {
    for (int i = 0; i < 20 && core_->state() != State::kRun; ++i) step();
    ASSERT_EQ(core_->state(), State::kRun);
  }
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

// wheel_predict_s = wheel_timeout_s: no DECEL window, STOP at wheel_timeout_s (docs/safety.md).
TEST_F(CoreTest, StaleWheelSpeedsStopAtOnce) {
  safety_.wheel_predict_s = safety_.wheel_timeout_s;
  make_core();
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
      expect_decel_step(prev, r.command, safety_.decel_rad_s2, kDt);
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

TEST_F(CoreTest, WheelSpeedLossInDecelStops) {
  start();
  for (int i = 0; i < 300; ++i) step();
  CycleResult r = run_until(State::kDecel, 2000, /*pose=*/false, /*wheels=*/true);
  ASSERT_EQ(r.state, State::kDecel);
  step(false, true);
  const double last_wheels = now_ - kDt;
  r = run_until(State::kStop, 100, false, false);
  ASSERT_EQ(r.state, State::kStop);
  EXPECT_STREQ(r.change.reason, "wheel_speeds_timeout");
  EXPECT_EQ(r.command.norm(), 0.0);
  EXPECT_LE(r.change.time_s - last_wheels, safety_.wheel_timeout_s + kDt + 1e-9);
  EXPECT_GT(r.change.time_s - last_wheels, safety_.wheel_timeout_s - 1e-9);
}

TEST_F(CoreTest, WheelSpeedLossBeforeTheStartHoldsAndStartsWhenTheyReturn) {
  for (int i = 0; i < 3; ++i) step(/*pose=*/false, /*wheels=*/true);
  const int stale = static_cast<int>(safety_.wheel_timeout_s * kRate) + 2;
  for (int i = 0; i < stale; ++i) step(false, false);  // the wheel speeds go stale
  for (int i = 0; i < 100; ++i) {  // then poses only
    const CycleResult r = step(/*pose=*/true, /*wheels=*/false);
    EXPECT_EQ(r.state, State::kWaitData) << i;
    EXPECT_EQ(wire_mode(r.state), protocol::CommandMode::kHold);
    EXPECT_EQ(r.command.norm(), 0.0);
  }
  const CycleResult r = run_until(State::kRun, 10, true, true);
  EXPECT_EQ(r.state, State::kRun);
  EXPECT_STREQ(r.change.reason, "started");
}

TEST_F(CoreTest, WheelSpeedLossInStopRestartsTheRecoveryHold) {
  start();
  run_until(State::kStop, 20, true, false);
  ASSERT_EQ(core_->state(), State::kStop);
  const int half_hold = static_cast<int>(0.5 * safety_.recovery_hold_s * kRate);
  for (int i = 0; i < half_hold; ++i) EXPECT_EQ(step().state, State::kStop);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(step(true, false).state, State::kStop);  // lost again
  const double back = now_;
  const CycleResult r = run_until(State::kRun, 200, true, true);
  ASSERT_EQ(r.state, State::kRun);
  // The hold counts from the second return, not from the first.
  EXPECT_GE(r.change.time_s - back, safety_.recovery_hold_s - 1e-9);
}

TEST_F(CoreTest, WheelSpeedLossAfterTheEndStaysFinished) {
  start();
  const int max_steps = static_cast<int>((traj_->duration_s() + 10.0) * kRate);
  ASSERT_EQ(run_until(State::kFinished, max_steps, true, true).state, State::kFinished);
  for (int i = 0; i < 50; ++i) {
    const CycleResult r = step(true, false);
    EXPECT_EQ(r.state, State::kFinished);
    EXPECT_EQ(wire_mode(r.state), protocol::CommandMode::kStop);
    EXPECT_EQ(r.command.norm(), 0.0);
  }
}

TEST_F(CoreTest, EndOfTrajectoryRampIsExactlyTheDecelerationRate) {
  EXPECT_GT(decel_steps_to_the_end(), 1);
}

// Every RUN command after the start-up cycle lies in [floor, u_max] (the controller's box): the
// floor is u_min until it is released for the stop at rest at the end of the path
// (skid/wheel_floor.hpp); there the commands follow the reference below u_min towards rest.
TEST_F(CoreTest, RunCommandsStayWithinTheWheelSpeedBoundsAndFollowTheReferenceToRest) {
  // The default 8 s ramps: a stop within the acceleration bound (the fixture's 1.5 s is not).
  core_.reset();
  CircleParams cp;
  cp.laps = 0.06;
  traj_ = make_circle(cp);
  make_core();
  start();
  const WheelFloor& floor = core_->controller().wheel_floor();
  ASSERT_EQ(floor.rests().size(), 1u);
  const double release_s = floor.release_begin_s(floor.rests()[0]);
  const int max_steps = static_cast<int>((traj_->duration_s() + 2.0) * kRate);
  int run = 0, released = 0;
  WheelSpeeds last = WheelSpeeds::Zero();
  for (int i = 0; i < max_steps; ++i) {
    const CycleResult r = step();
    if (r.state != State::kRun) break;
    ++run;
    // The command belongs to the plan's stage 1, one stage after the trajectory time.
    const WheelSpeeds lo = floor.at(r.trajectory_time_s + cfg_.ocp.stage_dt_s);
    for (int s = 0; s < 2; ++s) {
      EXPECT_GE(r.command(s), lo(s) - 1e-9) << "cycle " << i;
      if (r.trajectory_time_s + cfg_.ocp.stage_dt_s < release_s) {
        EXPECT_GE(r.command(s), cfg_.ocp.u_min(s) - 1e-9) << "cycle " << i;
      }
      EXPECT_LE(r.command(s), cfg_.ocp.u_max(s) + 1e-9) << "cycle " << i;
    }
    released += r.command.maxCoeff() < cfg_.ocp.u_min.minCoeff() - 1e-6;
    last = r.command;
  }
  EXPECT_GT(run, 100);
  EXPECT_GT(released, 10);  // not vacuous: the release reached the wire
  EXPECT_LT(last.maxCoeff(), 0.5 * cfg_.ocp.u_min.minCoeff()) << "the last RUN command";
  EXPECT_EQ(core_->state(), State::kDecel);  // the end of the path, then the ramp to 0
}

// The cycle that enters RUN sends a command from the measured speeds, never below u_min.
TEST_F(CoreTest, FirstRunCommandAfterStartIsWithinTheWheelSpeedBounds) {
  const CycleResult r = run_until(State::kRun, 20, true, true);
  ASSERT_EQ(r.state, State::kRun);
  for (int s = 0; s < 2; ++s) EXPECT_GE(r.command(s), cfg_.ocp.u_min(s) - 1e-9);
}

// Consecutive RUN commands 1 ms apart change by at most du * 1 ms (docs/safety.md, "Rate limit").
TEST_F(CoreTest, SentCommandRateWithinTheBoundAtOneKilohertz) {
  safety_.control_rate_hz = 1000.0;
  make_core();
  const double period = 1e-3;
  WheelSpeeds prev = WheelSpeeds::Zero();
  bool have_prev = false;
  for (int i = 0; i < 3000; ++i) {
    const CycleResult r = sensor_cycle();  // the period is 1 / control_rate_hz = 1 ms
    if (r.state != State::kRun) { have_prev = false; continue; }
    if (have_prev)
      for (int s = 0; s < 2; ++s) {
        EXPECT_LE(r.command(s) - prev(s), cfg_.ocp.du_max(s) * period + 1e-9) << i;
        EXPECT_GE(r.command(s) - prev(s), cfg_.ocp.du_min(s) * period - 1e-9) << i;
      }
    prev = r.command;
    have_prev = true;
  }
}

// A real solver failure, not an absurd input: the workspace bound ocp.x_max lies 0.3 m beyond the
// path; the platform is then measured 1 m beyond it, so no plan from x_0 can satisfy the state
// bound and every QP is infeasible. Each such cycle is a fallback; the K-th in a row DECELs.
TEST_F(CoreTest, InfeasibleQpsInARowDecelerate) {
  double x_hi = -1e300;
  for (double t = 0.0; t <= traj_->duration_s(); t += 0.01) x_hi = std::max(x_hi, traj_->sample(t).pose(0));
  cfg_.ocp.x_max(0) = x_hi + 0.3;
  // The fed pose is 1.3 m off the reference (so the state bound makes every QP infeasible): the
  // off-path guard (its own tests: daemon_path_guard_test) is opened to reach the K failures.
  safety_.max_path_error_m = 100.0;
  make_core();
  start();
  for (int i = 0; i < 50; ++i) ASSERT_FALSE(step().fallback) << "feasible while on the path";
  CycleResult r;
  int fallbacks = 0, n = 0, failed = 0;
  while (n < 400) {
    const double tr = core_->trajectory_time_s();
    const ReferenceSample ref = traj_->sample(tr);
    const WheelSpeeds u = Model(cfg_.platform).wheel_speeds(ref.speed_mps, ref.yaw_rate_radps);
    core_->on_wheels(now_, {u(1), u(0), u(0), u(1)}, wheel_seq_++);
    core_->on_pose(now_, now_, ref.pose + Pose(x_hi + 1.3 - ref.pose(0), 0.0, 0.0), pose_seq_++);
    r = core_->cycle(now_);
    now_ += kDt;
    ++n;
    if (r.state != State::kRun) break;
    fallbacks += r.fallback;
    failed += r.solve.status == SolveStatus::kFailed;
    EXPECT_TRUE(std::isfinite(r.command(0)) && std::isfinite(r.command(1)));
  }
  ASSERT_EQ(r.state, State::kDecel) << "after " << n << " cycles, " << fallbacks << " fallbacks";
  EXPECT_STREQ(r.change.reason, "consecutive_failures");
  EXPECT_EQ(r.solve.status, SolveStatus::kFailed) << r.solve.BriefReport();
  EXPECT_GE(failed + 1, safety_.max_consecutive_failures) << "real failures, not non-finite input";
}

// --- start gate, late wheel speeds, rate bound (docs/safety.md) -------------------------------

// Every pair of consecutive RUN/DECEL commands: |du| <= du * period (tolerance 1e-9: rounding).
struct RateChecker {
  const OcpParams& ocp;
  double period_s;
  bool have = false;
  WheelSpeeds prev = WheelSpeeds::Zero();
  int checked = 0;
  void add(const CycleResult& r) {
    if (wire_mode(r.state) != protocol::CommandMode::kRun) { have = false; return; }
    if (have && !r.initialised) {
      ++checked;
      for (int s = 0; s < 2; ++s) {
        EXPECT_LE(r.command(s) - prev(s), ocp.du_max(s) * period_s + 1e-9) << to_string(r.state);
        EXPECT_GE(r.command(s) - prev(s), ocp.du_min(s) * period_s - 1e-9) << to_string(r.state);
      }
    }
    prev = r.command;
    have = true;
  }
};

class GateTest : public CoreTest {
 protected:
  // A longer arc (0.1 laps of the 12 m circle: 3.8 m) so that mid-trajectory is metres away.
  void remake(double rate_hz, double laps = 0.1) {
    CircleParams cp;
    cp.laps = laps;
    cp.ramp_s = 1.5;
    traj_ = make_circle(cp);
    safety_.control_rate_hz = rate_hz;
    make_core();
  }
  // Sensors of a platform standing (or driving) at the reference time t, offset in x.
  CycleResult step_at(double t_ref, double dx_m, double period_s, bool wheels = true,
                      double dheading_rad = 0.0, double dy_m = 0.0) {
    const ReferenceSample ref = traj_->sample(t_ref);
    const WheelSpeeds u = Model(cfg_.platform).wheel_speeds(ref.speed_mps, ref.yaw_rate_radps);
    if (wheels) core_->on_wheels(now_, {u(1), u(0), u(0), u(1)}, wheel_seq_++);
    if (n_++ % pose_every_ == 0)
      core_->on_pose(now_, now_, ref.pose + Pose(dx_m, dy_m, dheading_rad), pose_seq_++);
    const CycleResult r = core_->cycle(now_);
    now_ += period_s;
    return r;
  }
  // A fresh core at kRate, started on the reference, 100 cycles of RUN, then STOP by 10 cycles
  // without wheel speeds; *t_stop is the trajectory time it stopped at.
  void stop_after_a_start(double* t_stop) {
    remake(kRate);
    for (int i = 0; i < 20 && core_->state() != State::kRun; ++i) step_at(0.0, 0.0, kDt);
    ASSERT_EQ(core_->state(), State::kRun);
    for (int i = 0; i < 100; ++i) step_at(core_->trajectory_time_s(), 0.0, kDt);
    for (int i = 0; i < 10; ++i) step_at(core_->trajectory_time_s(), 0.0, kDt, /*wheels=*/false);
    ASSERT_EQ(core_->state(), State::kStop);
    *t_stop = core_->trajectory_time_s();
  }
  // 1 kHz with wheel_predict_s 10 ms and wheel_timeout_s 40 ms (a DECEL window of 30 ms): n
  // cycles on the reference from the start, in RUN at the end.
  void run_with_a_decel_window(int n, RateChecker* rate = nullptr) {
    safety_.wheel_predict_s = 0.01;
    safety_.wheel_timeout_s = 0.04;
    remake(1000.0);
    for (int i = 0; i < n; ++i) {
      const CycleResult r = step_at(core_->trajectory_time_s(), 0.0, 1e-3);
      if (rate) rate->add(r);
    }
    ASSERT_EQ(core_->state(), State::kRun);
  }
};

TEST_F(GateTest, PlatformSixAndAHalfMetresAwayHoldsAndReportsTheDistance) {
  remake(kRate);
  CycleResult r;
  for (int i = 0; i < 300; ++i) {
    r = step_at(0.0, 6.5, kDt);
    ASSERT_EQ(r.state, State::kWaitData) << "cycle " << i;
    EXPECT_EQ(r.command.norm(), 0.0);
  }
  ASSERT_NE(r.gate_reason, nullptr);
  EXPECT_STREQ(r.gate_reason, "start_position_error");
  EXPECT_NEAR(r.gate_position_error_m, 6.5, 0.01);  // perfect pose: only the estimator's rounding
  EXPECT_STREQ(core_->counters().gate_last_reason, "start_position_error");
  EXPECT_GT(core_->counters().gate_blocked_cycles, 250);
  // Brought to the start, it starts (once the estimator has moved to the new fixes: 3 s at most).
  for (int i = 0; i < 300 && r.state != State::kRun; ++i) r = step_at(0.0, 0.0, kDt);
  EXPECT_EQ(r.state, State::kRun);
  EXPECT_EQ(r.gate_reason, nullptr);
}

TEST_F(GateTest, HeadingErrorAboveTheLimitHolds) {
  remake(kRate);
  CycleResult r;
  for (int i = 0; i < 100; ++i) {
    r = step_at(0.0, 0.0, kDt, true, safety_.start.max_heading_error_rad + 0.05);
    ASSERT_EQ(r.state, State::kWaitData);
  }
  EXPECT_STREQ(r.gate_reason, "start_heading_error");
  EXPECT_NEAR(r.gate_heading_error_rad, safety_.start.max_heading_error_rad + 0.05, 1e-6);
}

TEST_F(GateTest, RestartedCoreMidTrajectoryHoldsAwayFromTheStart) {
  remake(kRate);
  const double t_mid = 0.7 * traj_->duration_s();
  const Pose a = traj_->sample(0.0).pose, b = traj_->sample(t_mid).pose;
  ASSERT_GT(std::hypot(a(0) - b(0), a(1) - b(1)), 4 * safety_.start.max_position_error_m);
  // A new process: a new core, the platform where the old one left it.
  for (int i = 0; i < 300; ++i) {
    const CycleResult r = step_at(t_mid, 0.0, kDt);
    ASSERT_NE(wire_mode(r.state), protocol::CommandMode::kRun) << "cycle " << i;
  }
  EXPECT_STREQ(core_->counters().gate_last_reason, "start_position_error");
}

TEST_F(GateTest, JoinNearestRejoinsMidTrajectoryThenTimeIsMonotone) {
  safety_.start.join = StartJoin::kNearest;
  remake(kRate);
  const double t_mid = 0.6 * traj_->duration_s();
  CycleResult r;
  for (int i = 0; i < 20 && r.state != State::kRun; ++i) r = step_at(t_mid, 0.0, kDt);
  ASSERT_EQ(r.state, State::kRun);
  // The join table's resolution is 0.01 s; the platform is on the reference at t_mid.
  EXPECT_NEAR(r.trajectory_time_s, t_mid, 0.011);
  double t_prev = r.trajectory_time_s;
  for (int i = 0; i < 100; ++i) {
    r = step_at(core_->trajectory_time_s(), 0.0, kDt);
    ASSERT_EQ(r.state, State::kRun);
    EXPECT_GE(r.trajectory_time_s, t_prev);
    t_prev = r.trajectory_time_s;
  }
}

// Wheel speeds lost in RUN at 1 kHz for 5, 15 and 50 ms with wheel_predict_s = 10 ms and
// wheel_timeout_s = 40 ms: predict (RUN), DECEL after 10 ms, STOP after 40 ms.
TEST_F(GateTest, WheelSpeedLossPredictsThenDeceleratesThenStops) {
  const double period = 1e-3;
  safety_.wheel_predict_s = 0.01;
  safety_.wheel_timeout_s = 0.04;
  for (double loss_s : {0.005, 0.015, 0.05}) {
    remake(1000.0);
    RateChecker rate{cfg_.ocp, period};
    for (int i = 0; i < 300; ++i) rate.add(step_at(core_->trajectory_time_s(), 0.0, period));
    ASSERT_EQ(core_->state(), State::kRun);
    const double last_wheels = now_ - period;
    const long predicted0 = core_->counters().wheel_predicted_cycles;
    double decel_at = -1.0, stop_at = -1.0;
    const int n = static_cast<int>(std::lround(loss_s / period));
    for (int i = 0; i < n; ++i) {
      const CycleResult r = step_at(core_->trajectory_time_s(), 0.0, period, /*wheels=*/false);
      rate.add(r);
      if (r.mode_changed && r.state == State::kDecel) decel_at = r.change.time_s;
      if (r.mode_changed && r.state == State::kStop) stop_at = r.change.time_s;
    }
    if (loss_s < safety_.wheel_predict_s) {
      EXPECT_EQ(core_->state(), State::kRun) << loss_s;
      EXPECT_GT(core_->counters().wheel_predicted_cycles - predicted0, 0) << loss_s;
    } else if (loss_s < safety_.wheel_timeout_s) {
      EXPECT_EQ(core_->state(), State::kDecel) << loss_s;
      EXPECT_NEAR(decel_at - last_wheels, safety_.wheel_predict_s, period + 1e-9) << loss_s;
      // The wheel speeds return before the timeout: back to RUN, rate-limited from the ramp.
      const CycleResult back = step_at(core_->trajectory_time_s(), 0.0, period);
      rate.add(back);
      EXPECT_EQ(back.state, State::kRun);
      EXPECT_STREQ(back.change.reason, "wheel_speeds_resumed");
      for (int i = 0; i < 50; ++i) rate.add(step_at(core_->trajectory_time_s(), 0.0, period));
      EXPECT_EQ(core_->state(), State::kRun);
    } else {
      EXPECT_EQ(core_->state(), State::kStop) << loss_s;
      EXPECT_NEAR(decel_at - last_wheels, safety_.wheel_predict_s, period + 1e-9) << loss_s;
      EXPECT_NEAR(stop_at - last_wheels, safety_.wheel_timeout_s, period + 1e-9) << loss_s;
    }
    EXPECT_GT(rate.checked, 250);
  }
}

// --- safety claims without a test before (docs/safety.md; tools/mutants.list names each) -------

// decel_rad_s2 below the rate bound (0.1 against du 0.2, the smallest valid value is u_max / 10 s
// = 0.08): each DECEL step of the faster wheel is exactly decel_rad_s2 * T, so a ramp up to 2x
// too steep, which the rate limit alone would let through, is seen. (At decel_rad_s2 = du the
// rate limit caps it.)
TEST_F(CoreTest, DecelerationBelowTheRateBoundRampsAtItsOwnRate) {
  safety_.decel_rad_s2 = 0.1;
  make_core();
  EXPECT_GT(decel_steps_to_the_end(), 1);
}

// A stall in DECEL (no cycle for 0.3 s = 30 periods) never delays the STOP: the next step is the
// ramp over the whole time since the last command, decel_rad_s2 * 0.31 s (docs/safety.md, "Rate
// limit": in DECEL the whole time counts).
TEST_F(CoreTest, StallInDecelDoesNotDelayTheStop) {
  start();
  for (int i = 0; i < 300; ++i) step();
  CycleResult r = run_until(State::kDecel, 2000, /*pose=*/false, /*wheels=*/true);
  ASSERT_EQ(r.state, State::kDecel);
  const WheelSpeeds prev = r.command;
  const double t_prev = now_ - kDt;
  ASSERT_GT(prev.minCoeff(), safety_.decel_rad_s2 * 0.5) << "still well above 0 (no side at 0 yet)";
  now_ += 0.3;
  r = step(false, true);  // wheel speeds of this cycle: fresh
  ASSERT_EQ(r.state, State::kDecel);
  const double dt = now_ - kDt - t_prev;
  expect_decel_step(prev, r.command, safety_.decel_rad_s2, dt);
}

// A stall longer than what is left of the DECEL ramp ends it at rest, never past 0: the cycle
// after it is the STOP with 0 on the wire, not a step beyond 0 (docs/safety.md, "Rate limit").
TEST_F(CoreTest, StallAtTheEndOfDecelStopsAtRest) {
  start();
  for (int i = 0; i < 300; ++i) step();
  CycleResult r = run_until(State::kDecel, 2000, /*pose=*/false, /*wheels=*/true);
  ASSERT_EQ(r.state, State::kDecel);
  while (r.state == State::kDecel && r.command.cwiseAbs().maxCoeff() >= 0.5 * safety_.decel_rad_s2)
    r = step(false, true);
  ASSERT_EQ(r.state, State::kDecel);
  ASSERT_GT(r.command.cwiseAbs().minCoeff(), 0.0) << "both sides still moving";
  now_ += 0.9;  // the ramp's step over the stall (0.9 s at decel_rad_s2) is beyond what is left
  r = step(false, true);
  EXPECT_EQ(r.state, State::kStop);
  EXPECT_TRUE(r.command.isZero()) << r.command.transpose();
}

// After a stall in RUN the stream resumes as a ramp: the first command moves at most 10 periods'
// worth of du from the last one (docs/safety.md, "Rate limit"), however long the stall and
// whatever the controller asks. Here the wheel speeds after a 30 ms stall say the platform sped
// up by 0.05 rad/s (a disturbance), so the controller's u_1 (within du * 0.1 s = 0.02 of the
// measured u_0) lies >= 0.03 above the last command: the clamp is active and must be 10 * du * T.
TEST_F(GateTest, StallInRunResumesAsARamp) {
  const double period = 1e-3;
  remake(1000.0);
  for (int i = 0; i < 300; ++i) step_at(core_->trajectory_time_s(), 0.0, period);
  ASSERT_EQ(core_->state(), State::kRun);
  const WheelSpeeds prev = step_at(core_->trajectory_time_s(), 0.0, period).command;
  now_ += 0.03;  // the stall: no cycle for 30 periods
  const WheelSpeeds w = prev + WheelSpeeds(0.05, 0.05);
  core_->on_wheels(now_, {w(1), w(0), w(0), w(1)}, wheel_seq_++);
  const CycleResult r = core_->cycle(now_);
  ASSERT_EQ(r.state, State::kRun);
  for (int s = 0; s < 2; ++s)
    EXPECT_NEAR(r.command(s) - prev(s), cfg_.ocp.du_max(s) * 10.0 * period, 1e-9)
        << "side " << s << ": at the 10-period bound, not du x 31 ms";
}

// A DECEL for late wheel speeds pauses the trajectory time (docs/safety.md, "What each fault
// does"): back in RUN, the reference continues where the platform left it.
TEST_F(GateTest, LateWheelSpeedDecelPausesTheTrajectoryTime) {
  const double period = 1e-3;
  ASSERT_NO_FATAL_FAILURE(run_with_a_decel_window(300));
  double t_decel = -1.0;
  int decel_cycles = 0;
  for (int i = 0; i < 15; ++i) {
    const CycleResult r = step_at(core_->trajectory_time_s(), 0.0, period, /*wheels=*/false);
    if (r.state != State::kDecel) continue;
    if (t_decel < 0.0) t_decel = r.trajectory_time_s;
    EXPECT_EQ(r.trajectory_time_s, t_decel) << "DECEL cycle " << decel_cycles;
    ++decel_cycles;
  }
  ASSERT_GE(decel_cycles, 4);
  const CycleResult back = step_at(core_->trajectory_time_s(), 0.0, period);
  ASSERT_EQ(back.state, State::kRun);
  EXPECT_EQ(back.trajectory_time_s, t_decel);
  const CycleResult next = step_at(core_->trajectory_time_s(), 0.0, period);
  EXPECT_NEAR(next.trajectory_time_s - t_decel, period, 1e-12);
}

// The start gate applies to every recovery from STOP (docs/safety.md, "Start gate"): a platform
// moved 2 m while stopped stays in STOP with fresh data, and RUNs when it is back.
TEST_F(GateTest, RecoveryAwayFromTheReferenceHolds) {
  double t_stop = 0.0;
  ASSERT_NO_FATAL_FAILURE(stop_after_a_start(&t_stop));
  // Fresh data for 10 x recovery_hold_s, the platform 2 m beside the reference (y: the circle
  // leaves the origin along x; 2 m along the path ahead it would rejoin, docs/safety.md).
  const int n = static_cast<int>(10 * safety_.recovery_hold_s * kRate);
  for (int i = 0; i < n; ++i) {
    const CycleResult r = step_at(t_stop, 0.0, kDt, true, 0.0, 2.0);
    ASSERT_EQ(r.state, State::kStop) << "cycle " << i;
    EXPECT_EQ(r.command.norm(), 0.0);
  }
  EXPECT_STREQ(core_->counters().gate_last_reason, "start_position_error");
  // The estimate runs on odometry between the poses (every 5th cycle, the reference's wheel
  // speeds): measured 2.039 m; 0.1 m allows 2.5x that.
  EXPECT_NEAR(core_->counters().gate_last_position_error_m, 2.0, 0.1);
  CycleResult r;
  for (int i = 0; i < 400 && r.state != State::kRun; ++i) r = step_at(t_stop, 0.0, kDt);
  ASSERT_EQ(r.state, State::kRun);
  EXPECT_STREQ(r.change.reason, "recovered");
}

// A recovery on the pause clock rejoins the reference point nearest the platform within 2 m of
// path ahead of the paused point (docs/safety.md, "Recovery and the trajectory clock"): a platform
// that rolled on 0.8 m along the path joins beside itself, not 0.8 m behind (forward only it
// would have to loop round to reach that); 3 m on it is beyond the search and the gate holds.
TEST_F(GateTest, RecoveryRejoinsBesideThePlatformAheadOnThePath) {
  for (double ahead_m : {0.8, 3.0}) {
    double t_stop = 0.0;
    ASSERT_NO_FATAL_FAILURE(stop_after_a_start(&t_stop));
    // The reference time ahead_m further along the path (the circle leaves at speed).
    double t_ahead = t_stop, walked = 0.0;
    for (Vec2 last = traj_->sample(t_stop).pose.head<2>(); walked < ahead_m; t_ahead += 1e-3) {
      const Vec2 q = traj_->sample(t_ahead).pose.head<2>();
      walked += (q - last).norm();
      last = q;
    }
    CycleResult r;
    const int n = static_cast<int>(10 * safety_.recovery_hold_s * kRate);
    for (int i = 0; i < n && r.state != State::kRun; ++i) r = step_at(t_ahead, 0.0, kDt);
    if (ahead_m < 2.0) {
      ASSERT_EQ(r.state, State::kRun) << ahead_m;
      EXPECT_STREQ(r.change.reason, "recovered");
      // Beside the platform, within the odometry's drift between the fixes (the fed wheel
      // speeds are the reference's, 0.25 m/s: 0.2 s of trajectory time is 5 cm).
      EXPECT_NEAR(core_->trajectory_time_s(), t_ahead, 0.2) << "rejoined beside the platform";
      EXPECT_GT(core_->trajectory_time_s(), t_stop + 0.5 * (t_ahead - t_stop));
    } else {
      EXPECT_EQ(r.state, State::kStop) << ahead_m;
      EXPECT_STREQ(core_->counters().gate_last_reason, "start_position_error");
    }
  }
}

// A recovery never rejoins past a stop of the reference (docs/safety.md, "Recovery and the
// trajectory clock"): a straight run at 0.25 m/s that stops for 5 s at x = 2 m; the platform
// stopped by a wheel-speed loss shortly before and found 0.3 m beyond the stop point rejoins at the
// stop (and waits there), not on the motion after it, which is nearer but 5 s later.
TEST_F(GateTest, RecoveryNeverRejoinsPastAStop) {
  std::ostringstream csv;
  csv << "t,x,y\n";
  for (int i = 0; i <= 300; ++i) {
    const double t = 0.1 * i;
    const double x = t < 8.0 ? 0.25 * t : t < 13.0 ? 2.0 : 2.0 + 0.25 * (t - 13.0);
    csv << t << "," << x << ",0\n";
  }
  const std::string path = ::testing::TempDir() + "skid_rejoin_stop.csv";
  std::ofstream(path) << csv.str();
  std::string err;
  traj_ = load_trajectory_file(path, &err);
  std::remove(path.c_str());
  ASSERT_TRUE(traj_) << err;
  safety_.control_rate_hz = kRate;
  make_core();
  for (int i = 0; i < 20 && core_->state() != State::kRun; ++i) step_at(0.0, 0.0, kDt);
  ASSERT_EQ(core_->state(), State::kRun);
  while (core_->trajectory_time_s() < 7.0) step_at(core_->trajectory_time_s(), 0.0, kDt);
  for (int i = 0; i < 10; ++i) step_at(core_->trajectory_time_s(), 0.0, kDt, /*wheels=*/false);
  ASSERT_EQ(core_->state(), State::kStop);
  // The stop is at x = 2 m (the reference there from about 8 s to 13 s); the platform 2.3 m on.
  const double t_beyond = 13.0 + 0.3 / 0.25;
  CycleResult r;
  const int n = static_cast<int>(10 * safety_.recovery_hold_s * kRate);
  for (int i = 0; i < n && r.state != State::kRun; ++i) r = step_at(t_beyond, 0.0, kDt);
  ASSERT_EQ(r.state, State::kRun);
  EXPECT_LT(core_->trajectory_time_s(), 12.0) << "rejoined past the stop's wait";
  EXPECT_GT(core_->trajectory_time_s(), 7.0);
}

// Late wheel speeds are replaced by the plan's prediction, the last sent command (docs/safety.md,
// "Late wheel speeds"), not by the late sample itself. The last sample before the loss reads
// 0.1 rad/s below the commands (at constant speed, 2.5 s into the arc): while it is current the
// NLP starts from it and the commands fall at the rate bound; once it is late (> 2 periods) the
// NLP starts from the last command, the tracking pulls the commands back up and they stop
// falling (measured: +du * T per cycle on both sides). The late sample kept as u_0 would keep
// them falling by du * T per cycle.
TEST_F(GateTest, LateWheelSpeedsArePredictedByTheLastCommand) {
  const double period = 1e-3;
  ASSERT_NO_FATAL_FAILURE(run_with_a_decel_window(2500));
  WheelSpeeds prev = step_at(core_->trajectory_time_s(), 0.0, period).command;
  const WheelSpeeds w = prev - WheelSpeeds(0.1, 0.1);
  core_->on_wheels(now_, {w(1), w(0), w(0), w(1)}, wheel_seq_++);
  int predicted = 0;
  for (int i = 0; i < 9; ++i) {
    const CycleResult r = step_at(core_->trajectory_time_s(), 0.0, period, /*wheels=*/false);
    ASSERT_EQ(r.state, State::kRun);
    if (r.wheels_predicted) {
      ++predicted;
      for (int s = 0; s < 2; ++s) EXPECT_GE(r.command(s), prev(s) - 1e-9) << "cycle " << i << " side " << s;
    } else {
      for (int s = 0; s < 2; ++s) EXPECT_LT(r.command(s), prev(s)) << "the sample is current: falls";
    }
    prev = r.command;
  }
  EXPECT_EQ(predicted, 6);  // ages 3..8 ms: late (> 2 ms), not yet wheel_predict_s
}

// A DECEL for late wheel speeds near u_min ramps below it; back in RUN the stream climbs into
// [u_min, u_max] within the rate bound, never as a step (docs/safety.md, "Rate limit"). At the
// start of the arc the left command is 0.1004 rad/s (u_min 0.1); 25 ms without wheel speeds
// (DECEL after 10 ms) take it to 0.0990. (Measured before the fix: a 0.00097 rad/s step, 4.9x
// du * T, when the box clamp came after the rate limit.)
TEST_F(GateTest, ResumeBelowUMinClimbsBackWithinTheRateBound) {
  const double period = 1e-3;
  // The weights the 0.1004 rad/s above were measured with (the defaults before docs/velocity.md).
  cfg_.ocp.effort = EffortTerm::kAbsolute;
  cfg_.ocp.q_rate = cfg_.ocp.q_rate_terminal = Vec3(2.0, 2.0, 2.0);
  make_core();
  RateChecker rate{cfg_.ocp, period};
  ASSERT_NO_FATAL_FAILURE(run_with_a_decel_window(20, &rate));
  double lowest = 1e300;
  for (int i = 0; i < 25; ++i) {
    const CycleResult r = step_at(core_->trajectory_time_s(), 0.0, period, /*wheels=*/false);
    rate.add(r);
    lowest = std::min(lowest, r.command.minCoeff());
  }
  ASSERT_EQ(core_->state(), State::kDecel);
  ASSERT_LT(lowest, cfg_.ocp.u_min.minCoeff()) << "the ramp went below u_min";
  bool in_box = false;
  for (int i = 0; i < 100; ++i) {
    const CycleResult r = step_at(core_->trajectory_time_s(), 0.0, period);
    rate.add(r);
    ASSERT_EQ(r.state, State::kRun) << i;
    const bool inside = (r.command - cfg_.ocp.u_min).minCoeff() >= -1e-9 &&
                        (cfg_.ocp.u_max - r.command).minCoeff() >= -1e-9;
    if (in_box) {
      EXPECT_TRUE(inside) << "left the box again at cycle " << i;
    }
    in_box = in_box || inside;
  }
  EXPECT_TRUE(in_box) << "back in [u_min, u_max] within 100 ms";
  EXPECT_GT(rate.checked, 140);
}

TEST(StartParams, ConfigKeysAreReadAndValidated) {
  AppConfig c;
  std::string err;
  ASSERT_TRUE(apply_config_yaml("daemon: {wheel_predict_s: 0.015, start: {join: nearest, "
                                "max_position_error_m: 0.3, max_heading_error_rad: 0.2}}",
                                &c, &err)) << err;
  EXPECT_EQ(c.daemon.start.join, StartJoin::kNearest);
  EXPECT_EQ(c.daemon.start.max_position_error_m, 0.3);
  EXPECT_EQ(c.daemon.start.max_heading_error_rad, 0.2);
  EXPECT_EQ(c.daemon.wheel_predict_s, 0.015);
  AppConfig bad;
  EXPECT_FALSE(apply_config_yaml("daemon: {start: {join: middle}}", &bad, &err));
  EXPECT_NE(err.find("daemon.start.join"), std::string::npos) << err;
  SafetyParams p;
  p.wheel_predict_s = -0.001;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("wheel_predict_s: must be"), std::string::npos) << err;
  p = SafetyParams();
  p.start.max_position_error_m = 0.0;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("start.max_position_error_m: must be"), std::string::npos) << err;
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
