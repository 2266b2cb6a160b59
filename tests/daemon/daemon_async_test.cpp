// solver.threading: async (programs/skid-nmpcd/solver_thread.*, docs/daemon.md "Solver threading"):
// the
// command side in simulated time with the solver side stepped by hand (deterministic), then once
// with the real solver thread. The hazards: a command that is not the newest plan's at the
// current time, a stale plan that is not taken as a failure (no DECEL), a plan of the run before
// a stop that drives after the recovery, a delay compensation that is not the measured one or
// not bounded.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "daemon_core/core.hpp"
#include "support/core_rig.hpp"
#include "support/decel_step.hpp"
#include "skid/config.hpp"
#include "skid-nmpcd/solver_thread.hpp"

namespace skid {
namespace {

constexpr double kRate = 100.0;  // fewer solves than 1 kHz; the logic does not depend on the rate
constexpr double kDt = 1.0 / kRate;

class AsyncTest : public test::CoreRigOn<::testing::TestWithParam<SolverBackend>> {
 protected:
  AsyncTest() { wheel_seq_ = pose_seq_ = 1; }  // the streams' first sequence number
  // ramp_s 0 keeps CircleParams' default 8 s: a stop at rest within the acceleration bound.
  void make(SolverBackend backend, double laps = 0.02, double ramp_s = 1.5) {
    CircleParams cp;
    cp.laps = laps;
    if (ramp_s > 0.0) cp.ramp_s = ramp_s;
    traj_ = make_circle(cp);
    cfg_.solver.backend = backend;
    cfg_.solver.threading = SolverThreading::kAsync;
    cfg_.solver.async.max_plan_age_s = 0.035;
    cfg_.solver.async.max_delay_s = 0.02;
    safety_.control_rate_hz = kRate;
    safety_.wheel_timeout_s = 0.05;
    safety_.recovery_hold_s = 0.3;
    safety_.max_consecutive_failures = 5;
    make_core();
    std::string err;
    async_ = make_async_solver(cfg_.platform, cfg_.ocp, cfg_.solver, *traj_, 100000, &err);
    ASSERT_TRUE(async_) << err;
    core_->set_async_planner(&async_->command);
  }
  // Perfect sensors on the reference at the core's trajectory time (test::CoreRig).
  CycleResult cycle(bool wheels = true) { return sensor_cycle(Pose::Zero(), wheels); }
  // The solver side serves the newest request and its plan is ready delay_s after it.
  bool solve(double delay_s) {
    if (!async_->worker.solve()) return false;
    async_->worker.publish(now_ - kDt + delay_s);
    return true;
  }
  void start() {
    for (int i = 0; i < 20 && core_->state() != State::kRun; ++i) started_ = cycle();
    ASSERT_EQ(core_->state(), State::kRun);
  }

  std::unique_ptr<AsyncSolver> async_;
  CycleResult started_;  // the start cycle
};

std::string backend_name(const ::testing::TestParamInfo<SolverBackend>& i) {
  return i.param == SolverBackend::kRti ? "rti" : "ipopt";
}

// RUN's command is the newest plan's command at the cycle's time (then rate-limited): checked
// against the solver side's own plan, re-sampled here, every cycle for 2 s with a new plan every
// second cycle, on both backends.
TEST_P(AsyncTest, CommandIsTheNewestPlanSampledAtTheCurrentTime) {
  make(GetParam());
  start();
  const double du = std::min(-cfg_.ocp.du_min.maxCoeff(), cfg_.ocp.du_max.minCoeff());
  WheelSpeeds last = started_.command;
  int compared = 0, solved = 0;
  CommandPlan plan;
  for (int i = 0; i < 200; ++i) {
    const double delay_s = async_->worker.delay_s();  // what the next solve compensates
    if (i % 2 == 0 && solve(0.004)) {
      ++solved;
      // What the command side got: the solver's plan, stage 0 at estimate + delay.
      async_->worker.controller().command_plan(now_ - kDt + delay_s, &plan);
    }
    const double t = now_;
    const CycleResult r = cycle();
    ASSERT_EQ(r.state, State::kRun) << "cycle " << i;
    EXPECT_FALSE(r.fallback) << "cycle " << i;
    if (solved >= 1) {
      // The plan's command at t, within the bounds, then the rate limit from the last command
      // (the core's, one period; the ramp-up of the circle runs at the du bound).
      const WheelSpeeds want = plan.sample(t).cwiseMax(cfg_.ocp.u_min).cwiseMin(cfg_.ocp.u_max);
      const WheelSpeeds sent = want.cwiseMax(last + kDt * cfg_.ocp.du_min).cwiseMin(last + kDt * cfg_.ocp.du_max);
      ++compared;
      EXPECT_NEAR(r.command(0), sent(0), 1e-12) << "cycle " << i;
      EXPECT_NEAR(r.command(1), sent(1), 1e-12) << "cycle " << i;
    }
    EXPECT_TRUE((r.command.array() >= cfg_.ocp.u_min.array() - 1e-12).all());
    EXPECT_TRUE((r.command.array() <= cfg_.ocp.u_max.array() + 1e-12).all());
    EXPECT_LE((r.command - last).cwiseAbs().maxCoeff(), du * kDt + 1e-12) << "rate bound, cycle " << i;
    last = r.command;
  }
  EXPECT_EQ(compared, 198);  // the first request comes with the first RUN cycle: solved at i = 2
  EXPECT_EQ(async_->worker.failed_solves(), 0);
  EXPECT_EQ(async_->worker.adopted_starts(), 1);
  EXPECT_EQ(async_->command.stale_cycles(), 0);
}

// The stop at rest at the end of the path: the plan's floor is released there
// (skid/wheel_floor.hpp) and the command side clamps to the plan's sampled floor, not u_min, so
// the stream follows the reference below u_min towards rest; never below the floor, nor below
// u_min before the release.
TEST_P(AsyncTest, CommandsFollowTheReferenceToRestAtTheEndOfThePath) {
  make(GetParam(), 0.06, 0.0);
  start();
  const WheelFloor& floor = core_->controller().wheel_floor();
  ASSERT_EQ(floor.rests().size(), 1u);
  const double release_s = floor.release_begin_s(floor.rests()[0]);
  int released = 0, run = 0;
  WheelSpeeds last = WheelSpeeds::Zero();
  for (int i = 0; i < static_cast<int>((traj_->duration_s() + 2.0) * kRate); ++i) {
    if (i % 2 == 0) solve(0.004);
    const CycleResult r = cycle();
    if (r.state != State::kRun) break;
    ++run;
    // The plan samples between stages: the floor is the lowest of the stages around u*_1's.
    const double t = r.trajectory_time_s + cfg_.ocp.stage_dt_s;
    const WheelSpeeds lo = floor.at(t - cfg_.ocp.stage_dt_s).cwiseMin(floor.at(t + cfg_.ocp.stage_dt_s));
    EXPECT_TRUE((r.command.array() >= lo.array() - 1e-12).all()) << "cycle " << i;
    if (t + cfg_.ocp.stage_dt_s < release_s) {
      EXPECT_TRUE((r.command.array() >= cfg_.ocp.u_min.array() - 1e-12).all()) << "cycle " << i;
    }
    released += r.command.maxCoeff() < cfg_.ocp.u_min.minCoeff() - 1e-6;
    last = r.command;
  }
  EXPECT_GT(run, 1000);
  EXPECT_GT(released, 10);
  EXPECT_LT(last.maxCoeff(), 0.5 * cfg_.ocp.u_min.minCoeff()) << "the last RUN command";
  EXPECT_EQ(core_->state(), State::kDecel);
}

// The first solve of every start (and of a recovery) is a single real-time iteration from the
// adopted start-up plan, not the solver's one-time set-up or a cold converged solve: under load
// that took longer than daemon.max_consecutive_failures stale cycles with Ipopt, so every start
// decelerated (docs/daemon.md, "Solver threading").
TEST_P(AsyncTest, FirstSolveOfEveryStartIsOneRealTimeIteration) {
  make(GetParam());
  for (int run = 0; run < 2; ++run) {
    for (int i = 0; i < 200 && core_->state() != State::kRun; ++i) cycle();
    ASSERT_EQ(core_->state(), State::kRun) << "run " << run;
    cycle();  // the start cycle sends the start-up plan's command; this one the first request
    ASSERT_TRUE(solve(0.004));
    const CycleResult r = cycle();
    ASSERT_EQ(r.state, State::kRun);
    EXPECT_TRUE(r.solve.usable()) << "run " << run;
    EXPECT_LE(r.solve.iterations, cfg_.solver.common.max_iter) << "run " << run;  // cold: 27
    // Stop (wheel speeds lost) and recover: a new start adopts a new start-up plan.
    for (int i = 0; i < 400 && core_->state() == State::kRun; ++i) cycle(false);
    ASSERT_NE(core_->state(), State::kRun);
  }
  EXPECT_EQ(async_->worker.adopted_starts(), 2);
}

#if SKID_WITH_IPOPT
INSTANTIATE_TEST_SUITE_P(Backends, AsyncTest,
                         ::testing::Values(SolverBackend::kRti, SolverBackend::kIpopt), backend_name);
#else
INSTANTIATE_TEST_SUITE_P(Backends, AsyncTest, ::testing::Values(SolverBackend::kRti), backend_name);
#endif

class AsyncRti : public AsyncTest {};

// The solver stops delivering: each cycle whose newest plan is older than max_plan_age_s is a
// fallback, and max_consecutive_failures of them in a row decelerate, as K failed solves do in
// sync mode; the ramp is DECEL's (expect_decel_step).
TEST_F(AsyncRti, StalePlanIsTheFallbackAndDeceleratesAfterKCycles) {
  make(SolverBackend::kRti);
  start();
  for (int i = 0; i < 20; ++i) {
    solve(0.002);
    cycle();
  }
  ASSERT_TRUE(solve(0.002));  // newest plan: estimate at the last cycle's time
  const double estimate_s = now_ - kDt;
  int fresh = 0;
  CycleResult r;
  WheelSpeeds prev = WheelSpeeds::Zero();
  for (;;) {
    const double age = now_ - estimate_s;
    prev = r.command;
    r = cycle();
    if (age <= cfg_.solver.async.max_plan_age_s + 1e-9) {
      ++fresh;
      ASSERT_FALSE(r.fallback) << "age " << age;
      ASSERT_EQ(r.state, State::kRun);
    } else {
      ASSERT_TRUE(r.fallback) << "age " << age;
      if (r.state != State::kRun) break;
    }
    ASSERT_LT(fresh, 100);
  }
  // Fresh at ages 0.01, 0.02, 0.03 s (max_plan_age_s 0.035), then K = 5 stale cycles, the 5th
  // in DECEL.
  EXPECT_EQ(r.state, State::kDecel);
  EXPECT_STREQ(r.change.reason, "consecutive_failures");
  EXPECT_EQ(fresh, 3);
  EXPECT_EQ(async_->command.stale_cycles(), safety_.max_consecutive_failures);
  for (int i = 0; i < 10; ++i) {
    prev = r.command;
    r = cycle();
    ASSERT_EQ(r.state, State::kDecel);
    expect_decel_step(prev, r.command, safety_.decel_rad_s2, kDt);
  }
}

// After a STOP and the recovery, a plan the solver finished for the run before the stop is never
// used: the command side answers from the new start-up plan until the solver has adopted it.
TEST_F(AsyncRti, PlanFromBeforeAStopNeverDrivesAfterTheRecovery) {
  make(SolverBackend::kRti);
  start();
  for (int i = 0; i < 10; ++i) {
    solve(0.002);
    cycle();
  }
  ASSERT_TRUE(async_->worker.solve());  // the old run's last request, not yet published
  CycleResult r;
  for (int i = 0; i < 20 && r.state != State::kStop; ++i) r = cycle(/*wheels=*/false);
  ASSERT_EQ(r.state, State::kStop);
  for (int i = 0; i < 100 && r.state != State::kRun; ++i) r = cycle();
  ASSERT_EQ(r.state, State::kRun);
  ASSERT_STREQ(r.change.reason, "recovered");
  async_->worker.publish(now_);  // the old plan arrives late
  const long start_cycles = async_->command.start_plan_cycles();
  const long taken = async_->command.plans_taken();
  r = cycle();
  EXPECT_EQ(async_->command.start_plan_cycles(), start_cycles + 1) << "answered from the start plan";
  EXPECT_EQ(async_->command.plans_taken(), taken) << "the old run's plan was not taken";
  ASSERT_TRUE(solve(0.002));
  EXPECT_EQ(async_->worker.adopted_starts(), 2);
  r = cycle();
  EXPECT_EQ(async_->command.plans_taken(), taken + 1);
  EXPECT_FALSE(r.fallback);
}

// The delay compensation is the delay_quantile of the measured hand-over delays, at most
// max_delay_s.
TEST_F(AsyncRti, DelayCompensationIsTheMeasuredQuantileBounded) {
  cfg_.solver.async.delay_quantile = 0.95;
  make(SolverBackend::kRti);
  start();
  EXPECT_EQ(async_->worker.delay_s(), 0.0);  // nothing measured yet
  for (int i = 0; i < 64; ++i) {
    cycle();
    ASSERT_TRUE(solve(i % 16 == 0 ? 0.008 : 0.001));  // 4 of 64 at 8 ms
  }
  // 95 % of 64 = the 61st of the sorted delays: one of the four slow ones.
  EXPECT_NEAR(async_->worker.delay_s(), 0.008, 1e-9);
  for (int i = 0; i < 64; ++i) {
    cycle();
    ASSERT_TRUE(solve(0.05));  // beyond max_delay_s
  }
  EXPECT_EQ(async_->worker.delay_s(), cfg_.solver.async.max_delay_s);
  for (int i = 0; i < 64; ++i) {
    cycle();
    ASSERT_TRUE(solve(0.001));
  }
  EXPECT_NEAR(async_->worker.delay_s(), 0.001, 1e-9);  // the window forgets
}

// The real solver thread at 1 kHz against a command side at 100 Hz in real time for 1 s.
TEST_F(AsyncRti, RealSolverThreadDeliversPlans) {
  cfg_.solver.async.max_plan_age_s = 0.1;  // this test checks the hand-over, not the machine's load
  make(SolverBackend::kRti);
  start();
  const int64_t t0 = rt::now_ns();
  const double base_s = now_;  // the daemon clock of this test at t0
  SolverThread thread(&async_->worker, rt::RtSettings{}, 1000000,
                      t0 - static_cast<int64_t>(base_s * 1e9));
  thread.start();
  EXPECT_EQ(thread.rt_messages(), "");
  long run = 0;
  for (int i = 0; i < 100; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    now_ = base_s + rt::ns_to_s(rt::now_ns() - t0);
    run += cycle().state == State::kRun;
  }
  thread.stop();
  EXPECT_EQ(run, 100);
  EXPECT_GT(async_->worker.solves(), 10);
  EXPECT_GT(async_->command.plans_taken(), 10);
  EXPECT_EQ(async_->worker.failed_solves(), 0);
  EXPECT_GT(async_->worker.delay_s(), 0.0);  // measured on the real clock
}

}  // namespace
}  // namespace skid
