// The mission lifecycle of the daemon core (docs/operator.md, "Lifecycle"): the core and the real
// controller at 1 kHz in simulated time, closed around the simulated platform, with operator
// requests taken at cycle boundaries as the loop hands them over. Asserted on the platform's
// true motion (at rest after a pause, back on the path after a resume, nothing on the wire after
// an abort) and on what the core reports (mode changes, answers, results, missions let go).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "app_config/app_config.hpp"
#include "daemon_core/core.hpp"
#include "daemon_core/mission.hpp"
#include "skid/config.hpp"
#include "skid/plant.hpp"
#include "support/core_rig.hpp"

namespace skid {
namespace {

constexpr double kPeriod = 1e-3;
constexpr double kClockOffset = 10.0;  // daemon clock = plant time + this

std::unique_ptr<Trajectory> circle(double laps, double speed_mps = CircleParams{}.speed_mps) {
  CircleParams cp;
  cp.laps = laps;
  cp.speed_mps = speed_mps;
  cp.ramp_s = 3.0;
  return make_circle(cp);
}

class Lifecycle : public test::CoreRig {
 protected:
  void SetUp() override {
    safety_.control_rate_hz = 1.0 / kPeriod;
    clock_offset_s_ = kClockOffset;
  }

  std::unique_ptr<Mission> mission(const char* id, double laps,
                                   double speed_mps = CircleParams{}.speed_mps) {
    std::string err;
    auto m = make_mission(id, circle(laps, speed_mps), ReferencePrep{}, cfg_.platform, cfg_.ocp,
                          cfg_.solver, &err);
    EXPECT_NE(m, nullptr) << err;
    return m;
  }

  // The core with `first` as its start-up mission; the platform at rest at its start.
  void begin(std::unique_ptr<Mission> first, bool autostart) {
    const Pose start = first->trajectory->sample(0.0).pose;
    make_core(std::move(first));
    core_->set_autostart(autostart);
    make_plant(cfg_.plant, start);
  }

  // One cycle: samples in, the cycle, the command to the platform, one plant step; what the
  // cycle let go and reported kept.
  CycleResult cycle() {
    const CycleResult r = plant_period();
    for (Mission* m : r.retired)
      if (m) retired_.emplace_back(m);
    if (r.result_ready) results_.push_back(r.result);
    if (wire_mode(r.state) == protocol::CommandMode::kRun) ++run_cycles_;
    return r;
  }
  void run_for(double s) {
    for (long k = 0; k < static_cast<long>(s / kPeriod); ++k) cycle();
  }
  // Runs until the core is in `state` (at most max_s); false when it never got there.
  bool run_until(State state, double max_s) {
    for (long k = 0; k < static_cast<long>(max_s / kPeriod); ++k)
      if (cycle().state == state) return true;
    return false;
  }
  OperatorAck request(OperatorCommand c, std::unique_ptr<Mission> m = nullptr) {
    OperatorRequest q;
    q.id = ++request_id_;
    q.command = c;
    q.mission = m.release();
    q.by.set("tester");
    core_->take_request(q);
    const CycleResult r = cycle();
    EXPECT_TRUE(r.acked);
    EXPECT_EQ(r.ack.id, q.id);
    return r.ack;
  }
  // Start of a circle prepared twice ("m2 from rest", "m2 moving"), as the interface sends it
  // while the platform moves; the cycle that takes it.
  CycleResult start_prepared_twice(double laps, double speed_mps) {
    OperatorRequest q;
    q.id = ++request_id_;
    q.command = OperatorCommand::kStart;
    q.mission = mission("m2 from rest", laps, speed_mps).release();
    q.moving = mission("m2 moving", laps, speed_mps).release();
    q.by.set("tester");
    core_->take_request(q);
    return cycle();
  }
  const ModeChange* change(State to, const char* reason) const {
    for (const ModeChange& m : core_->mode_changes())
      if (m.to == to && std::strcmp(m.reason, reason) == 0) return &m;
    return nullptr;
  }
  double platform_error_m() const {
    const Pose ref = core_->mission()->trajectory->sample(core_->trajectory_time_s()).pose;
    return std::hypot(plant_->true_pose()(0) - ref(0), plant_->true_pose()(1) - ref(1));
  }

  std::vector<std::unique_ptr<Mission>> retired_;
  std::vector<MissionResult> results_;
  uint64_t request_id_ = 0;
  long run_cycles_ = 0;
};

// mission.autostart false: fresh data within the start gate do not move the platform; Start does.
TEST_F(Lifecycle, WithoutAutostartTheMissionWaitsForStart) {
  begin(mission("m1", 0.1), /*autostart=*/false);
  run_for(3.0);
  EXPECT_EQ(core_->state(), State::kWaitData);
  EXPECT_STREQ(core_->hold_reason(), "waiting for start");
  EXPECT_EQ(run_cycles_, 0);
  const OperatorAck a = request(OperatorCommand::kStart);
  EXPECT_TRUE(a.accepted) << a.detail;
  ASSERT_TRUE(run_until(State::kRun, 1.0));
  EXPECT_NE(change(State::kRun, "started"), nullptr);
}

// Pause: DECEL at decel_rad_s2 to STOP, the platform at rest within the ramp's distance, the
// trajectory clock waiting, no recovery while paused however fresh the data; Resume: RUN again
// through the gate ("resumed") and back on the path.
TEST_F(Lifecycle, PauseStopsThePlatformAndResumeRejoinsThePath) {
  begin(mission("m1", 0.5), true);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  run_for(12.0);
  const Vec2 at_pause = plant_->true_pose().head<2>();
  const double v_mps = plant_->true_rate().head<2>().norm();
  EXPECT_TRUE(request(OperatorCommand::kPause).accepted);
  EXPECT_EQ(core_->state(), State::kDecel);
  ASSERT_TRUE(run_until(State::kStop, 6.0));
  EXPECT_NE(change(State::kStop, "paused"), nullptr);
  const double t_paused = core_->trajectory_time_s();
  run_for(3.0);
  EXPECT_EQ(core_->state(), State::kStop);
  EXPECT_TRUE(core_->paused());
  EXPECT_DOUBLE_EQ(core_->trajectory_time_s(), t_paused);
  EXPECT_LT(plant_->true_rate().head<2>().norm(), 1e-3);
  // The ramp from v at decel x r, plus the drive's lag at that speed.
  const double a_mps2 = safety_.decel_rad_s2 * cfg_.platform.wheel_radius_m;
  const double rolled_m = (plant_->true_pose().head<2>() - at_pause).norm();
  EXPECT_LE(rolled_m, v_mps * v_mps / (2.0 * a_mps2) + v_mps * 0.5) << "v " << v_mps << " m/s";
  EXPECT_GT(rolled_m, 0.0);
  EXPECT_FALSE(request(OperatorCommand::kPause).accepted);  // already paused
  EXPECT_TRUE(request(OperatorCommand::kResume).accepted);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  EXPECT_NE(change(State::kRun, "resumed"), nullptr);
  run_for(10.0);
  EXPECT_EQ(core_->state(), State::kRun);
  EXPECT_LT(platform_error_m(), 0.05);
}

// Abort: DECEL, STOP, the mission let go (back to be freed off the loop) and its result; after
// it nothing starts and nothing moves until a new mission comes.
TEST_F(Lifecycle, AbortStopsAndClearsTheMission) {
  begin(mission("m1", 0.5), true);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  run_for(8.0);
  EXPECT_TRUE(request(OperatorCommand::kAbort).accepted);
  ASSERT_TRUE(run_until(State::kStop, 6.0));
  run_for(0.1);
  EXPECT_FALSE(core_->has_mission());
  EXPECT_STREQ(core_->hold_reason(), "no mission");
  ASSERT_EQ(retired_.size(), 1u);
  EXPECT_EQ(retired_[0]->id, "m1");
  ASSERT_EQ(results_.size(), 1u);
  EXPECT_STREQ(results_[0].outcome, "aborted");
  EXPECT_STREQ(results_[0].by.c_str(), "tester");
  const long run_before = run_cycles_;
  run_for(2.0);
  EXPECT_EQ(run_cycles_, run_before);
  const OperatorAck a = request(OperatorCommand::kStart);
  EXPECT_FALSE(a.accepted);
  EXPECT_STREQ(a.detail, "no mission loaded");
}

// A new reference within the gate but much slower where it joins (the platform would run past
// it): stopped first, not spliced.
TEST_F(Lifecycle, APreemptionOntoASlowerReferenceStopsFirst) {
  safety_.start.join = StartJoin::kNearest;
  begin(mission("m1", 0.5), true);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  run_for(8.0);
  const OperatorAck a = request(OperatorCommand::kStart, mission("m2", 0.3, 0.1));
  EXPECT_TRUE(a.accepted) << a.detail;
  EXPECT_EQ(std::strstr(a.detail, "spliced in"), nullptr) << a.detail;
  EXPECT_NE(change(State::kDecel, "preempted"), nullptr);
}

// Start with a mission running preempts it; a new reference that is not within the start gate of
// the platform (here it begins at the circle's start, metres behind) is not spliced: the running
// mission stops first, the new one is installed, and the gate holds it there: the platform does
// not drive towards a reference metres away.
TEST_F(Lifecycle, APreemptionThatDoesNotFitStopsFirst) {
  begin(mission("m1", 0.5), true);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  run_for(8.0);
  const OperatorAck a = request(OperatorCommand::kStart, mission("m2", 0.5));
  EXPECT_TRUE(a.accepted) << a.detail;
  EXPECT_NE(change(State::kDecel, "preempted"), nullptr);
  // A second preemption while the first waits for its stop is refused, its mission returned.
  const OperatorAck b = request(OperatorCommand::kStart, mission("m3", 0.5));
  EXPECT_FALSE(b.accepted);
  ASSERT_EQ(retired_.size(), 1u);
  EXPECT_EQ(retired_[0]->id, "m3");
  ASSERT_TRUE(run_until(State::kStop, 6.0));
  run_for(0.1);
  EXPECT_EQ(core_->mission()->id, "m2");
  ASSERT_EQ(results_.size(), 1u);
  EXPECT_STREQ(results_[0].mission_id.c_str(), "m1");
  EXPECT_STREQ(results_[0].outcome, "preempted");
  ASSERT_EQ(retired_.size(), 2u);
  EXPECT_EQ(retired_[1]->id, "m1");
  const long run_before = run_cycles_;
  run_for(3.0);
  EXPECT_EQ(run_cycles_, run_before);
  EXPECT_EQ(core_->state(), State::kWaitData);
  EXPECT_STREQ(core_->hold_reason(), "start gate");
}

// Start with a mission running whose reference is within the start gate of the platform (join
// nearest: the same circle a little slower, joined where the platform is): spliced in without a
// stop, the stream within the rate bound throughout (the new plan asks for other wheel speeds at
// once), and tracking on.
TEST_F(Lifecycle, APreemptionThatFitsIsSplicedWithoutAStop) {
  safety_.start.join = StartJoin::kNearest;
  begin(mission("m1", 0.5), true);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  run_for(8.0);
  const long changes_before = static_cast<long>(core_->mode_changes().size());
  OperatorRequest q;
  q.id = 99;
  q.command = OperatorCommand::kStart;
  q.mission = mission("m2", 0.3, 0.22).release();
  q.by.set("tester");
  core_->take_request(q);
  double worst_step = 0.0;
  bool have_prev = false;
  WheelSpeeds prev = WheelSpeeds::Zero();
  for (int k = 0; k < 3000; ++k) {
    const CycleResult r = cycle();
    if (k == 0) {
      EXPECT_TRUE(r.acked && r.ack.accepted) << r.ack.detail;
      EXPECT_NE(std::strstr(r.ack.detail, "spliced in"), nullptr) << r.ack.detail;
    }
    ASSERT_EQ(r.state, State::kRun) << "cycle " << k;
    if (have_prev) worst_step = std::max(worst_step, (r.command - prev).cwiseAbs().maxCoeff());
    prev = r.command;
    have_prev = true;
  }
  EXPECT_EQ(static_cast<long>(core_->mode_changes().size()), changes_before) << "no mode change";
  EXPECT_LE(worst_step, cfg_.ocp.du_max.maxCoeff() * kPeriod * 1.0000001);
  EXPECT_EQ(core_->mission()->id, "m2");
  ASSERT_EQ(results_.size(), 1u);
  EXPECT_STREQ(results_[0].outcome, "preempted");
  EXPECT_STREQ(results_[0].detail, "spliced");
  EXPECT_LT(platform_error_m(), 0.05);
}

// A Start while the platform moves carries the mission twice (prepared from rest, and from the
// platform's speed: OperatorRequest::moving). A splice runs the one for the moving platform and
// hands back the one from rest; a stop-first preemption keeps the one from rest (it starts from
// the stop) and hands back the other at once.
TEST_F(Lifecycle, ASpliceRunsTheMissionPreparedForTheMovingPlatform) {
  safety_.start.join = StartJoin::kNearest;
  begin(mission("m1", 0.5), true);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  run_for(8.0);
  const CycleResult r = start_prepared_twice(0.3, 0.22);
  ASSERT_TRUE(r.acked && r.ack.accepted) << r.ack.detail;
  EXPECT_NE(std::strstr(r.ack.detail, "spliced in"), nullptr) << r.ack.detail;
  EXPECT_EQ(core_->mission()->id, "m2 moving");
  std::vector<std::string> back;
  for (const auto& m : retired_) back.push_back(m->id);
  EXPECT_EQ(back, (std::vector<std::string>{"m1", "m2 from rest"}));
}

TEST_F(Lifecycle, AStopFirstPreemptionKeepsTheMissionPreparedFromRest) {
  begin(mission("m1", 0.5), true);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  run_for(8.0);
  const CycleResult r = start_prepared_twice(0.5, CircleParams{}.speed_mps);
  ASSERT_TRUE(r.acked && r.ack.accepted) << r.ack.detail;
  EXPECT_EQ(std::strstr(r.ack.detail, "spliced in"), nullptr) << r.ack.detail;
  ASSERT_EQ(retired_.size(), 1u);
  EXPECT_EQ(retired_[0]->id, "m2 moving");
  ASSERT_TRUE(run_until(State::kStop, 6.0));
  run_for(0.1);
  EXPECT_EQ(core_->mission()->id, "m2 from rest");
}

// A mission that reaches its end: FINISHED, completed; Start again runs it from its beginning
// (a closed circle ends where it began, inside the gate).
TEST_F(Lifecycle, ACompletedMissionCanBeStartedAgain) {
  begin(mission("m1", 0.1), true);
  ASSERT_TRUE(run_until(State::kFinished, 40.0));
  ASSERT_EQ(results_.size(), 1u);
  EXPECT_STREQ(results_[0].outcome, "completed");
  EXPECT_STREQ(core_->hold_reason(), "mission complete");
  EXPECT_FALSE(request(OperatorCommand::kResume).accepted);
  EXPECT_FALSE(request(OperatorCommand::kPause).accepted);
  EXPECT_TRUE(request(OperatorCommand::kStart).accepted);
  EXPECT_EQ(core_->trajectory_time_s(), 0.0);
}

// Requests that do not apply are refused and change nothing.
TEST_F(Lifecycle, RequestsThatDoNotApplyChangeNothing) {
  begin(mission("m1", 0.5), false);
  run_for(1.0);
  EXPECT_STREQ(request(OperatorCommand::kResume).detail, "not paused");
  EXPECT_STREQ(request(OperatorCommand::kPause).detail, "nothing to pause");
  EXPECT_EQ(core_->state(), State::kWaitData);
  EXPECT_TRUE(request(OperatorCommand::kStart).accepted);
  ASSERT_TRUE(run_until(State::kRun, 2.0));
  EXPECT_STREQ(request(OperatorCommand::kStart).detail, "the mission is already running");
  EXPECT_EQ(core_->state(), State::kRun);
  core_->request_stop(plant_->time_s() + kClockOffset, "signal");
  const OperatorAck a = request(OperatorCommand::kStart, mission("m2", 0.5));
  EXPECT_FALSE(a.accepted);
  EXPECT_STREQ(a.detail, "the daemon is stopping");
  ASSERT_EQ(retired_.size(), 1u);  // the refused mission, back to be freed
  EXPECT_EQ(core_->mission()->id, "m1");
}

}  // namespace
}  // namespace skid
