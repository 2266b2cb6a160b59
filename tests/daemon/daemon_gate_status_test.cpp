// The start gate as an operator sees it (docs/safety.md, "Start gate"; docs/daemon.md, "Health"):
// a platform placed beyond each limit holds the core, and the reason, the measured error and the
// limit reach the status record the loop pushes (Event::gate, copied from DaemonCore::gate_hold)
// and the texts the status side makes of it (STATUS=, the status line), and the summary says how
// long and why; within the limits the gate releases (RUN). With drive.direction bidirectional the
// heading is no reason to hold (docs/drive_direction.md).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "daemon_core/core.hpp"
#include "runtime/core_json.hpp"
#include "skid-nmpcd/daemon_summary.hpp"
#include "skid/config.hpp"
#include "skid-nmpcd/status_text.hpp"
#include "support/core_rig.hpp"

namespace skid {
namespace {

constexpr double kRate = 100.0;  // control rate [Hz]: fewer solver calls than 1 kHz
constexpr double kDt = 1.0 / kRate;
constexpr double kHalfPi = 1.57079632679489662;

// The numbers of a hold as the status text shows them ("<MODE> (<reason> <err> <unit> > <limit>,
// held <s> s)"); ok false when the text does not have that form.
struct ShownHold {
  bool ok = false;
  std::string mode, reason, unit;
  double error = 0.0, limit = 0.0, held_s = 0.0;
};
ShownHold parse(const std::string& text) {
  char mode[16] = {}, reason[32] = {}, unit[8] = {};
  ShownHold s;
  s.ok = std::sscanf(text.c_str(), "%15s (%31s %lf %7s > %lf, held %lf s)", mode, reason, &s.error,
                     unit, &s.limit, &s.held_s) == 6;
  s.mode = mode;
  s.reason = reason;
  s.unit = unit;
  return s;
}

class GateStatusTest : public test::CoreRig {
 protected:
  void make(DriveDirection direction = DriveDirection::kForwardOnly) {
    CircleParams cp;
    cp.laps = 0.1;  // 3.8 m of the 12 m circle
    cp.ramp_s = 1.5;
    traj_ = make_circle(cp);
    cfg_.ocp.direction = direction;
    safety_.control_rate_hz = kRate;
    safety_.wheel_timeout_s = 0.05;
    safety_.recovery_hold_s = 0.3;
    make_core();
  }
  // One cycle with perfect sensors: the platform at the reference pose of trajectory time t_ref
  // moved by dx_m along x (dy_m along y) and turned by dheading_rad, its wheels at the
  // reference's speeds (none when !wheels); a pose every 5th cycle.
  CycleResult cycle(double t_ref, double dx_m, double dheading_rad, bool wheels = true,
                    double dy_m = 0.0) {
    return sensor_cycle(t_ref, Pose(dx_m, dy_m, dheading_rad), wheels);
  }
  // Up to n cycles at the start pose offset by (dx_m, dheading_rad); stops early in RUN.
  CycleResult at_start(int n, double dx_m, double dheading_rad) {
    CycleResult r;
    for (int i = 0; i < n && r.state != State::kRun; ++i) r = cycle(0.0, dx_m, dheading_rad);
    return r;
  }
  // The periodic status record as ControlLoop::push_events fills its gate and mode.
  Event status() const {
    Event e;
    e.kind = EventKind::kStatus;
    e.time_s = now_;
    e.to = core_->state();
    e.traj_t_s = core_->trajectory_time_s();
    e.gate = core_->gate_hold();
    return e;
  }
  // Held: the gate's hold is open for `reason`, the status text shows it with the measured
  // error (within `tol` of `error`), the limit and how long it has held (about held_s when that
  // is >= 0); the text.
  std::string expect_held(const char* mode, const char* reason, const char* unit, double error,
                          double tol, double limit, double held_s) {
    const GateHold& g = core_->gate_hold();
    EXPECT_TRUE(g.open);
    EXPECT_STREQ(g.reason, reason);
    const std::string text = status_text(status());
    const ShownHold s = parse(text);
    EXPECT_TRUE(s.ok) << text;
    EXPECT_EQ(s.mode, mode) << text;
    EXPECT_EQ(s.reason, reason) << text;
    EXPECT_EQ(s.unit, unit) << text;
    EXPECT_NEAR(s.error, error, tol + 0.005) << text;  // 0.005: the text's two decimals
    EXPECT_NEAR(s.limit, limit, 0.005) << text;
    // Held since the first refused cycle: the text within its rounding (0.05 s) of the hold,
    // the hold within 5 cycles of the caller's count (the first fix comes within 5 cycles).
    EXPECT_NEAR(s.held_s, g.held_s(), 0.05 + 1e-9) << text;
    if (held_s >= 0.0) {
      EXPECT_NEAR(g.held_s(), held_s, 5 * kDt) << text;
    }
    EXPECT_GT(g.held_s(), 0.0) << text;
    EXPECT_EQ(mode_text(status().to, status().gate), text.substr(0, text.find(" t=")));
    return text;
  }
  // Within the limits: RUN, the hold closed as passed, the status text a plain RUN.
  void expect_released(const CycleResult& r) {
    ASSERT_EQ(r.state, State::kRun);
    const GateHold& g = core_->gate_hold();
    EXPECT_FALSE(g.open);
    EXPECT_TRUE(g.passed);
    const std::string text = status_text(status());
    EXPECT_EQ(text.rfind("RUN t=", 0), 0u) << text;
  }
};

TEST_F(GateStatusTest, PositionBeyondTheLimitIsShownWithTheDistanceThenReleases) {
  make();
  const double dx = safety_.start.max_position_error_m + 0.3;  // 0.8 m from the start
  const CycleResult r = at_start(200, dx, 0.0);
  ASSERT_EQ(r.state, State::kWaitData);
  EXPECT_EQ(r.command.norm(), 0.0);
  // Perfect pose at rest: the estimate is the fix (rounding only).
  const std::string text = expect_held("HOLD", "start_position_error", "m", dx, 1e-3,
                                       safety_.start.max_position_error_m, 199 * kDt);
  std::printf("STATUS=%s\n", text.c_str());
  EXPECT_NEAR(core_->gate_hold().position_error_m, dx, 1e-3);
  // Brought to the start: RUN once the estimator has moved to the new fixes (3 s at most).
  expect_released(at_start(300, 0.0, 0.0));
  const GateSummary g = gate_summary(*core_);
  ASSERT_EQ(g.holds.size(), 1u);
  EXPECT_STREQ(g.holds[0].reason, "start_position_error");
  EXPECT_GT(g.held_s, 199 * kDt);
  EXPECT_GE(g.held_s, g.blocked_cycles * kDt - 1e-9);  // every refused cycle is in the time held
  const Json j = to_json(g);
  EXPECT_EQ(j["holds"][0]["end"], "passed");
  EXPECT_EQ(j["holds"][0]["reason"], "start_position_error");
  EXPECT_DOUBLE_EQ(j["held_s"].get<double>(), g.held_s);
  EXPECT_DOUBLE_EQ(j["holds"][0]["max_position_error_m"].get<double>(),
                   safety_.start.max_position_error_m);
}

TEST_F(GateStatusTest, HeadingBeyondTheLimitIsShownWithTheErrorThenReleases) {
  make();
  const double dh = safety_.start.max_heading_error_rad + 0.17;  // 0.52 rad
  const CycleResult r = at_start(150, 0.0, dh);
  ASSERT_EQ(r.state, State::kWaitData);
  const std::string text = expect_held("HOLD", "start_heading_error", "rad", dh, 1e-6,
                                       safety_.start.max_heading_error_rad, 149 * kDt);
  std::printf("STATUS=%s\n", text.c_str());
  expect_released(at_start(300, 0.0, 0.0));
  const Json j = to_json(gate_summary(*core_));
  EXPECT_EQ(j["last_reason"], "start_heading_error");
  EXPECT_NEAR(j["last_heading_error_rad"].get<double>(), dh, 1e-6);
  EXPECT_EQ(j["holds"][0]["end"], "passed");
}

// After a recovery the gate holds in STOP, and the status says STOP with the reason.
TEST_F(GateStatusTest, RecoveryAwayFromTheReferenceIsShownInStop) {
  make();
  ASSERT_EQ(at_start(20, 0.0, 0.0).state, State::kRun);
  for (int i = 0; i < 100; ++i) cycle(core_->trajectory_time_s(), 0.0, 0.0);
  for (int i = 0; i < 10; ++i) cycle(core_->trajectory_time_s(), 0.0, 0.0, /*wheels=*/false);
  ASSERT_EQ(core_->state(), State::kStop);
  const double t_stop = core_->trajectory_time_s();
  // 2 m beside the path (y; the circle leaves the origin along x): a recovery rejoins the
  // nearest point of the path ahead (docs/safety.md), 2 m along it would be on the path.
  const double dy = 2.0;
  // 10 x recovery_hold_s: the estimator first rejects the fixes 2 m from its estimate as
  // outliers (the pose is stale meanwhile, no gate is evaluated), then restarts on them.
  const int n = static_cast<int>(10 * safety_.recovery_hold_s * kRate);
  for (int i = 0; i < n; ++i)
    ASSERT_EQ(cycle(t_stop, 0.0, 0.0, true, dy).state, State::kStop) << i;
  // The estimate runs on odometry between the fixes (the reference's wheel speeds at t_stop):
  // measured 2.039 m in daemon_core_test's RecoveryAwayFromTheReferenceHolds; 0.1 m allows 2.5x.
  expect_held("STOP", "start_position_error", "m", dy, 0.1, safety_.start.max_position_error_m,
              -1.0);
  CycleResult r;
  for (int i = 0; i < 400 && r.state != State::kRun; ++i) r = cycle(t_stop, 0.0, 0.0);
  expect_released(r);
  EXPECT_STREQ(r.change.reason, "recovered");
}

// A stop request (SIGTERM, send fault) while holding ends the hold: the summary says so.
TEST_F(GateStatusTest, StopRequestWhileHoldingClosesTheHold) {
  make();
  at_start(50, 1.0, 0.0);
  ASSERT_TRUE(core_->gate_hold().open);
  core_->request_stop(now_, "signal");
  EXPECT_FALSE(core_->gate_hold().open);
  const Json j = to_json(gate_summary(*core_));
  ASSERT_EQ(j["holds"].size(), 1u);
  EXPECT_EQ(j["holds"][0]["end"], "stop");
  EXPECT_EQ(status_text(status()).rfind("STOP t=", 0), 0u);
}

// Forward only, a start 90 degrees off holds (the platform would loop round to align).
TEST_F(GateStatusTest, ForwardOnlyNinetyDegreesOffHolds) {
  make(DriveDirection::kForwardOnly);
  ASSERT_EQ(at_start(100, 0.0, kHalfPi).state, State::kWaitData);
  expect_held("HOLD", "start_heading_error", "rad", kHalfPi, 1e-6,
              safety_.start.max_heading_error_rad, 99 * kDt);
}

// Bidirectional, the platform turns in place: a start 90 (and 180) degrees off runs at once,
// and the position limit still holds.
TEST_F(GateStatusTest, BidirectionalHeadingIsNoReasonToHoldButPositionIs) {
  for (double dh : {kHalfPi, -kHalfPi, 3.1}) {
    make(DriveDirection::kBidirectional);
    const CycleResult r = at_start(20, 0.0, dh);
    EXPECT_EQ(r.state, State::kRun) << dh;
    EXPECT_EQ(core_->counters().gate_blocked_cycles, 0) << dh;
    EXPECT_FALSE(core_->gate_hold().open);
  }
  make(DriveDirection::kBidirectional);
  const double dx = safety_.start.max_position_error_m + 0.3;
  ASSERT_EQ(at_start(100, dx, kHalfPi).state, State::kWaitData);
  expect_held("HOLD", "start_position_error", "m", dx, 1e-3, safety_.start.max_position_error_m,
              99 * kDt);
  EXPECT_NEAR(core_->gate_hold().max_heading_error_rad, 3.14159265, 1e-6);
}

// Bidirectional, the trajectory clock waits at its join time while the platform turns in place
// (StartAlignment, drive.align_heading_rad, docs/drive_direction.md): the reference must not run
// away from a platform that cannot follow yet. Once within the limit it runs for good; forward
// only it never waits (the gate's heading limit holds it instead).
TEST_F(GateStatusTest, BidirectionalClockWaitsUntilTheHeadingIsAligned) {
  make(DriveDirection::kBidirectional);
  ASSERT_EQ(at_start(20, 0.0, kHalfPi).state, State::kRun);
  for (int i = 0; i < 50; ++i) {
    const CycleResult r = cycle(0.0, 0.0, kHalfPi);
    ASSERT_EQ(r.state, State::kRun);
    EXPECT_TRUE(r.aligning) << i;
    EXPECT_EQ(r.trajectory_time_s, 0.0) << i;
  }
  EXPECT_GE(core_->counters().align_wait_cycles, 50);
  // Within the limit (half of it): the clock runs once the estimate has it. The fixes jump by
  // 1.5 rad with the wheels at rest, so the filter takes them only when it restarts at the fix
  // (estimator.max_rejected_in_row fixes, every 5th cycle here).
  const double inside = 0.5 * cfg_.ocp.align_heading_rad;
  const int restart = 5 * (cfg_.estimator.max_rejected_in_row + 2);
  CycleResult r;
  for (int i = 0; i < restart; ++i) r = cycle(0.0, 0.0, inside);
  EXPECT_FALSE(r.aligning);
  EXPECT_GT(r.trajectory_time_s, 0.0);
  // Released for good: a heading error beyond the limit again does not stop the clock.
  const double t_released = r.trajectory_time_s;
  for (int i = 0; i < restart; ++i) r = cycle(t_released, 0.0, kHalfPi);
  EXPECT_FALSE(r.aligning);
  EXPECT_NEAR(r.trajectory_time_s, t_released + restart * kDt, 1e-9);

  // Just beyond the limit it still waits (the limit, not merely "some" heading error).
  make(DriveDirection::kBidirectional);
  ASSERT_EQ(at_start(20, 0.0, 1.5 * cfg_.ocp.align_heading_rad).state, State::kRun);
  for (int i = 0; i < 10; ++i) r = cycle(0.0, 0.0, 1.5 * cfg_.ocp.align_heading_rad);
  EXPECT_TRUE(r.aligning);
  EXPECT_EQ(r.trajectory_time_s, 0.0);

  make(DriveDirection::kForwardOnly);
  ASSERT_EQ(at_start(20, 0.0, 0.2).state, State::kRun);  // inside the gate's 0.35 rad
  for (int i = 0; i < 10; ++i) r = cycle(0.0, 0.0, 0.2);
  EXPECT_FALSE(r.aligning);
  EXPECT_GT(r.trajectory_time_s, 0.0);
  EXPECT_EQ(core_->counters().align_wait_cycles, 0);
}

}  // namespace
}  // namespace skid
