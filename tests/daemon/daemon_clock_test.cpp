// The trajectory clock across a wheel-speed fault (docs/safety.md, "Recovery and the trajectory
// clock"): the daemon core and the real controller at 1 kHz in simulated time, closed around the
// simulated platform (hydraulic lag, slip, noisy sensors, VSLAM latency), with the wheel-speed
// stream cut for a while. pause: the trajectory time stops from the DECEL until the recovered RUN,
// so it ends that far behind the daemon's clock; catch_up: it keeps the schedule, the recovery
// passes the start gate against the moved reference, and the controller catches up within its
// bounds; a fault long enough that the moved reference is beyond the gate: no RUN.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "daemon_core/core.hpp"
#include "daemon_core/trajectory_clock.hpp"
#include "app_config/app_config.hpp"
#include "skid/config.hpp"
#include "skid/plant.hpp"

namespace skid {
namespace {

constexpr double kPeriod = 1e-3;      // daemon and low-level loop at 1 kHz, as on the platform
constexpr double kClockOffset = 10.0; // daemon clock = plant time + this

struct FaultRun {
  std::vector<CycleResult> results;
  double fault_start_s = 0.0;  // daemon clock
  double lag_before_s = 0.0;   // schedule lag just before the fault
  double max_rate_excess = 0.0;  // largest |du| beyond du * period over consecutive RUN commands
  long rate_pairs = 0;
  bool below_u_min = false;      // a RUN-state command outside [floor, u_max] (u_min but at a stop)
  std::vector<double> error_m;   // true position against the command's reference, RUN cycles
  double max_error_after_recovery_m = 0.0;  // ... its largest from the recovered RUN on
  double error_5s_after_recovery_m = -1.0;  // ... 5 s after it (-1: the run ended before)
};

class ClockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    CircleParams cp;
    cp.laps = 0.1;  // 3.8 m of the 12 m circle at 0.25 m/s: ~ 18 s including the ramps
    cp.ramp_s = 1.5;
    traj_ = make_circle(cp);
    safety_.control_rate_hz = 1.0 / kPeriod;  // the shipped timeouts: predict 50 ms, STOP 0.1 s
  }

  // Fault-free for run_before_s of daemon time after the start, no wheel speeds for fault_s,
  // then run_after_s more.
  FaultRun run(RecoveryClock clock, double run_before_s, double fault_s, double run_after_s) {
    safety_.recovery.clock = clock;
    DaemonCore core(cfg_.platform, cfg_.ocp, cfg_.solver, cfg_.estimator, safety_, *traj_);
    std::string err;
    EXPECT_TRUE(core.ok(&err)) << err;
    Plant plant(cfg_.plant, traj_->sample(0.0).pose);
    FaultRun out;
    uint32_t seq = 0, pose_seq = 0;
    double started_at = -1.0, recovered_at = -1.0;
    bool have_prev = false;
    WheelSpeeds prev = WheelSpeeds::Zero();
    for (long k = 0;; ++k) {
      const double now = plant.time_s() + kClockOffset;
      if (started_at < 0.0 && core.state() == State::kRun) started_at = now;
      const double since = started_at < 0.0 ? -1.0 : now - started_at;
      if (since >= run_before_s + fault_s + run_after_s || k > 100000) break;
      const bool fault = since >= run_before_s && since < run_before_s + fault_s;
      if (fault && out.fault_start_s == 0.0) {
        out.fault_start_s = now;
        out.lag_before_s = core.counters().schedule_lag_s;
      }
      if (!fault) core.on_wheels(now, plant.measure_wheel_speeds(), seq++);
      VslamFix fix;
      while (plant.poll_vslam(&fix)) core.on_pose(now, fix.capture_time_s + kClockOffset, fix.pose, pose_seq++);
      const CycleResult r = core.cycle(now);
      out.results.push_back(r);
      // Every pair of consecutive RUN-on-the-wire commands (the first one after a start or a
      // recovery starts from the measured speeds and is checked by the core's own tests).
      if (wire_mode(r.state) == protocol::CommandMode::kRun) {
        if (have_prev && !r.initialised) {
          ++out.rate_pairs;
          for (int s = 0; s < 2; ++s) {
            const double d = r.command(s) - prev(s);
            out.max_rate_excess = std::max({out.max_rate_excess, d - cfg_.ocp.du_max(s) * kPeriod,
                                            cfg_.ocp.du_min(s) * kPeriod - d});
          }
        }
        if (r.state == State::kRun) {
          // u_min, or its release for the stop at rest (skid/wheel_floor.hpp) at u*_1's stage.
          const WheelSpeeds lo =
              core.controller().wheel_floor().at(r.trajectory_time_s + cfg_.ocp.stage_dt_s);
          for (int s = 0; s < 2; ++s)
            out.below_u_min |= r.command(s) < lo(s) - 1e-9 || r.command(s) > cfg_.ocp.u_max(s) + 1e-9;
        }
        prev = r.command;
        have_prev = true;
      } else {
        have_prev = false;
      }
      if (r.mode_changed && std::string(r.change.reason) == "recovered") recovered_at = now;
      if (r.state == State::kRun) {
        const Pose ref = traj_->sample(r.trajectory_time_s).pose;
        const double e = std::hypot(plant.true_pose()(0) - ref(0), plant.true_pose()(1) - ref(1));
        out.error_m.push_back(e);
        if (recovered_at >= 0.0) {
          out.max_error_after_recovery_m = std::max(out.max_error_after_recovery_m, e);
          if (out.error_5s_after_recovery_m < 0.0 && now - recovered_at >= 5.0)
            out.error_5s_after_recovery_m = e;
        }
      }
      plant.set_command(wire_mode(r.state) == protocol::CommandMode::kRun ? r.command : WheelSpeeds::Zero());
      plant.step();
    }
    lag_after_s_ = core.counters().schedule_lag_s;
    counters_ = core.counters();
    final_state_ = core.state();
    gate_reason_ = core.counters().gate_last_reason;
    changes_ = core.mode_changes();
    return out;
  }
  // Daemon time from the fault's DECEL (the trajectory clock's last advance under pause) to the
  // recovered RUN; -1 when there was none.
  double paused_s() const {
    double from = -1.0;
    for (const ModeChange& m : changes_) {
      if (m.to == State::kDecel && from < 0.0) from = m.time_s;
      if (m.to == State::kRun && from >= 0.0) return m.time_s - from;
    }
    return -1.0;
  }
  bool recovered() const {
    for (const ModeChange& m : changes_)
      if (std::string(m.reason) == "recovered") return true;
    return false;
  }

  AppConfig cfg_;
  SafetyParams safety_;
  std::unique_ptr<Trajectory> traj_;
  double lag_after_s_ = 0.0;
  CoreCounters counters_;
  State final_state_ = State::kWaitData;
  const char* gate_reason_ = nullptr;
  std::vector<ModeChange> changes_;
};

// A 0.5 s wheel-speed fault at cruise speed: predict, DECEL, STOP, recovery after
// recovery_hold_s of fresh data, RUN again.
TEST_F(ClockTest, PauseFallsBehindTheScheduleByThePausedTime) {
  const FaultRun r = run(RecoveryClock::kPause, 3.0, 0.5, 7.0);
  ASSERT_TRUE(recovered());
  EXPECT_EQ(final_state_, State::kRun);
  const double paused = paused_s();
  // The fault (0.5 s) less the predicted 50 ms, plus the recovery hold: the trajectory clock
  // stood still that long.
  EXPECT_GE(paused, 0.5 - safety_.wheel_predict_s + safety_.recovery_hold_s - 2 * kPeriod);
  // The lag grew by that, the cycle that entered DECEL and the recovery's start-up solve cycle,
  // and what the clock's ramp from rest cost, less what the rejoin beside the platform gained
  // (to the ramp's discretisation: a period's worth).
  EXPECT_EQ(counters_.clock_ramps, 1);
  EXPECT_GT(counters_.clock_ramp_lost_s, 0.5);
  EXPECT_GE(counters_.rejoin_advance_s, 0.0);
  EXPECT_NEAR(lag_after_s_ - r.lag_before_s,
              paused + 2 * kPeriod + counters_.clock_ramp_lost_s - counters_.rejoin_advance_s,
              2 * kPeriod);
  EXPECT_GE(lag_after_s_, 0.5);
  EXPECT_LE(r.max_rate_excess, 1e-9) << "over " << r.rate_pairs << " pairs";
  EXPECT_GT(r.rate_pairs, 5000);
  EXPECT_FALSE(r.below_u_min);
  // The transient is bounded: the reference resumes beside the platform, its clock ramping from
  // the platform's speed, and the controller plans for the reference as the ramp moves it
  // (docs/safety.md, "Recovery and the trajectory clock"): within 2 cm 5 s after RUN resumes,
  // and a peak (the goal: 5 cm) within 3 cm, which a forward-only ramp from rest (the platform
  // at u_min ahead of a slower reference) exceeds. The measured figures are printed.
  std::printf("error after the recovery: peak %.2f cm, %.2f cm 5 s after RUN resumed\n",
              100.0 * r.max_error_after_recovery_m, 100.0 * r.error_5s_after_recovery_m);
  EXPECT_LE(r.max_error_after_recovery_m, 0.03);
  EXPECT_GE(r.error_5s_after_recovery_m, 0.0);
  EXPECT_LE(r.error_5s_after_recovery_m, 0.02);
}

TEST_F(ClockTest, CatchUpKeepsTheScheduleAndCatchesUpWithinTheBounds) {
  const FaultRun r = run(RecoveryClock::kCatchUp, 3.0, 0.5, 8.0);
  ASSERT_TRUE(recovered());
  EXPECT_EQ(final_state_, State::kRun);
  // The trajectory clock ran on through DECEL, STOP, the hold and the start-up solve.
  EXPECT_NEAR(lag_after_s_, r.lag_before_s, 1e-6);
  EXPECT_LE(lag_after_s_, 2 * kPeriod);  // only the first start's solve cycle
  EXPECT_LE(r.max_rate_excess, 1e-9) << "over " << r.rate_pairs << " pairs";
  EXPECT_GT(r.rate_pairs, 5000);
  EXPECT_FALSE(r.below_u_min);
  // Catching up: the platform resumes from rest behind a reference at cruise speed, the outer
  // wheel then runs at u_max (the bound) until the gap closes. Measured here: the gap peaks at
  // 0.44 m about 2 s after the recovery, 0.21 m at the end (8 s after the fault). The test: the
  // peak stays within the start gate's radius, and the gap shrinks steadily after it.
  const auto peak = std::max_element(r.error_m.begin(), r.error_m.end());
  EXPECT_LE(*peak, safety_.start.max_position_error_m);
  EXPECT_LE(r.error_m.back(), 0.6 * *peak);
  for (auto it = peak; it + 500 < r.error_m.end(); it += 500)
    EXPECT_LT(*(it + 500), *it) << "0.5 s steps after the peak";
}

// 3 s without wheel speeds at 0.25 m/s: the scheduled reference is ~0.75 m ahead of the stopped
// platform, beyond start.max_position_error_m (0.5 m): the recovery is refused, no RUN.
TEST_F(ClockTest, CatchUpAfterAFaultBeyondTheGateHolds) {
  const FaultRun r = run(RecoveryClock::kCatchUp, 3.0, 3.0, 2.0);
  EXPECT_FALSE(recovered());
  EXPECT_EQ(final_state_, State::kStop);
  ASSERT_NE(gate_reason_, nullptr);
  EXPECT_STREQ(gate_reason_, "start_position_error");
  // From the STOP on, never a RUN command, for the whole 2 s of fresh data after the fault.
  bool stopped = false;
  long after_stop = 0;
  for (const CycleResult& c : r.results) {
    stopped |= c.state == State::kStop;
    if (!stopped) continue;
    ++after_stop;
    ASSERT_NE(wire_mode(c.state), protocol::CommandMode::kRun) << "cycle " << after_stop;
    ASSERT_EQ(c.command.norm(), 0.0);
  }
  EXPECT_GT(after_stop, 4000);
  // The same fault with the paused clock recovers: the refusal is the moved reference's doing.
  run(RecoveryClock::kPause, 3.0, 3.0, 2.0);
  EXPECT_TRUE(recovered());
}

// The clock's steps add up to the integral of its ramp, the one the controller plans on
// (ClockRate::elapsed_s), and the ramp ends at rate 1; a join and a reset start it over.
TEST(TrajectoryClock, StepsAddUpToTheRampsIntegralAndEndAtRateOne) {
  TrajectoryClock clock;
  clock.join(2.0);
  clock.ramp_from(0.25, 0.5);  // rate 1 after 1.5 s
  const ClockRate planned = clock.rate();
  for (int i = 0; i < 1000; ++i) clock.advance(kPeriod);
  EXPECT_NEAR(clock.time_s(), 2.0 + planned.elapsed_s(1.0), 1e-12);
  EXPECT_NEAR(clock.rate().rate, 0.75, 1e-12);
  for (int i = 0; i < 2000; ++i) clock.advance(kPeriod);
  EXPECT_NEAR(clock.time_s(), 2.0 + planned.elapsed_s(3.0), 1e-12);
  EXPECT_EQ(clock.rate().rate, 1.0);
  clock.keep_schedule(10.0, 8.0);  // catch_up: the schedule's time, not past the end
  EXPECT_EQ(clock.time_s(), 8.0);
  clock.reset();
  EXPECT_EQ(clock.time_s(), 0.0);
  EXPECT_EQ(clock.rate().rate, 1.0);
  EXPECT_EQ(clock.rate().rate_per_s, 0.0);
}

TEST(RecoveryParams, ClockKeyIsReadAndValidated) {
  AppConfig c;
  std::string err;
  EXPECT_EQ(c.daemon.recovery.clock, RecoveryClock::kPause);  // the default (docs/safety.md)
  ASSERT_TRUE(apply_config_yaml("daemon: {recovery: {clock: catch_up}}", &c, &err)) << err;
  EXPECT_EQ(c.daemon.recovery.clock, RecoveryClock::kCatchUp);
  AppConfig bad;
  EXPECT_FALSE(apply_config_yaml("daemon: {recovery: {clock: later}}", &bad, &err));
  EXPECT_NE(err.find("daemon.recovery.clock"), std::string::npos) << err;
  EXPECT_NE(err.find("catch_up"), std::string::npos) << "names the choices: " << err;
}

}  // namespace
}  // namespace skid
