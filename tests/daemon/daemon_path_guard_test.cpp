// The off-path guard (docs/safety.md, "Off-path guard"): the daemon core and the real controller
// at 1 kHz in simulated time, closed around the simulated platform. On a reference the platform
// cannot drive (a turn tighter than forward-only wheels allow) the error grows; the guard stops
// it with reason off_path before the error exceeds the limit plus the stopping distance, and the
// stop is latched: fresh data within the start gate do not start it again. On a drivable
// reference it never trips.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "app_config/app_config.hpp"
#include "daemon_core/core.hpp"
#include "skid/config.hpp"
#include "skid/plant.hpp"
#include "support/core_rig.hpp"

namespace skid {
namespace {

constexpr double kPeriod = 1e-3;
constexpr double kClockOffset = 10.0;  // daemon clock = plant time + this

struct GuardRun {
  State final_state = State::kWaitData;
  std::vector<ModeChange> changes;
  CoreCounters counters;
  double max_true_error_m = 0.0;        // true position against the command's reference, RUN/DECEL
  double trip_wheel_speed_rad_s = 0.0;  // largest |command| at the trip
  long run_cycles_after_stop = 0;       // RUN on the wire after the first STOP
  double first_run_trajectory_time_s = -1.0;
};

class PathGuard : public test::CoreRig {
 protected:
  void SetUp() override {
    safety_.control_rate_hz = 1.0 / kPeriod;
    clock_offset_s_ = kClockOffset;
  }

  // The platform starts at rest at the reference pose of trajectory time start_s.
  GuardRun run(const Trajectory& traj, double duration_s, double start_s = 0.0) {
    make_core(traj);
    make_plant(cfg_.plant, traj.sample(start_s).pose);
    GuardRun out;
    bool stopped = false;
    double first_run_t = -1.0;
    for (long k = 0; k < static_cast<long>(duration_s / kPeriod); ++k) {
      plant_period(true, [&](const CycleResult& r) {
        if (first_run_t < 0.0 && r.state == State::kRun) first_run_t = r.trajectory_time_s;
        const bool run_on_wire = wire_mode(r.state) == protocol::CommandMode::kRun;
        if (r.mode_changed && std::strcmp(r.change.reason, "off_path") == 0 &&
            r.change.to == State::kDecel)
          out.trip_wheel_speed_rad_s = plant_->true_wheel_speeds().cwiseAbs().maxCoeff();
        if (r.state == State::kStop) stopped = true;
        if (stopped && run_on_wire) ++out.run_cycles_after_stop;
        if (run_on_wire) {
          const Pose ref = traj.sample(r.trajectory_time_s).pose;
          out.max_true_error_m = std::max(
              out.max_true_error_m,
              std::hypot(plant_->true_pose()(0) - ref(0), plant_->true_pose()(1) - ref(1)));
        }
      });
    }
    out.final_state = core_->state();
    out.first_run_trajectory_time_s = first_run_t;
    out.changes = core_->mode_changes();
    out.counters = core_->counters();
    core_.reset();  // it refers to `traj`, which the test body ends before the fixture
    return out;
  }

  static const ModeChange* find(const GuardRun& g, State to, const char* reason) {
    for (const ModeChange& m : g.changes)
      if (m.to == to && std::strcmp(m.reason, reason) == 0) return &m;
    return nullptr;
  }

  // Forward only, the inner wheel of a 1.5 m circle at 0.25 m/s would have to turn backwards:
  // the platform runs wide of it and the error grows.
  static std::unique_ptr<Trajectory> undrivable() {
    CircleParams cp;
    cp.diameter_m = 1.5;
    cp.center_m = Vec2(0.0, 0.75);
    cp.laps = 1.0;
    cp.ramp_s = 2.0;
    return make_circle(cp);
  }
};

// The stop comes from the guard, in time: the true error stays below the limit plus the distance
// the platform needs to stop from the speed it had at the trip (the DECEL ramp at decel_rad_s2,
// the persistence time and the drive's lag at that speed), with the errors logged in the change.
TEST_F(PathGuard, StopsAPlatformThatLeavesAnUndrivablePath) {
  const auto traj = undrivable();
  const GuardRun g = run(*traj, 40.0);
  const ModeChange* trip = find(g, State::kDecel, "off_path");
  ASSERT_NE(trip, nullptr) << "the guard never tripped; largest error "
                           << g.counters.path_error_max_m << " m";
  EXPECT_NE(find(g, State::kStop, "off_path"), nullptr);
  EXPECT_EQ(g.final_state, State::kStop);
  EXPECT_EQ(g.counters.off_path_trips, 1);
  EXPECT_TRUE(trip->path_error_m > safety_.max_path_error_m ||
              trip->path_heading_error_rad > safety_.max_path_heading_error_rad)
      << trip->path_error_m << " m, " << trip->path_heading_error_rad << " rad";
  const double v = g.trip_wheel_speed_rad_s * cfg_.platform.wheel_radius_m;  // [m/s]
  const double stop_m = v * (v / (safety_.decel_rad_s2 * cfg_.platform.wheel_radius_m)) / 2.0 +
                        v * (safety_.path_error_persist_s + 0.5);
  EXPECT_LE(g.max_true_error_m, safety_.max_path_error_m + stop_m)
      << "stopping distance allowed " << stop_m << " m";
}

// Latched: with a limit far inside the start gate the stopped platform is still within the gate,
// so without the latch it would recover and drive on.
TEST_F(PathGuard, TheStopIsLatchedUntilARestart) {
  safety_.max_path_error_m = 0.05;  // the gate (0.5 m) would let it start again at once
  const auto traj = undrivable();
  const GuardRun g = run(*traj, 40.0);
  ASSERT_NE(find(g, State::kStop, "off_path"), nullptr);
  EXPECT_EQ(find(g, State::kRun, "recovered"), nullptr);
  EXPECT_EQ(g.run_cycles_after_stop, 0);
  EXPECT_EQ(g.final_state, State::kStop);
}

// A drivable path (with the plant's VSLAM noise and latency) runs to its end without a trip, and
// the guard's recorded margin is real: errors were measured and stay below the limit.
TEST_F(PathGuard, NeverTripsOnADrivablePath) {
  CircleParams cp;
  cp.laps = 0.15;
  cp.ramp_s = 1.5;
  const auto traj = make_circle(cp);
  const GuardRun g = run(*traj, 35.0);
  EXPECT_EQ(g.counters.off_path_trips, 0);
  EXPECT_EQ(g.final_state, State::kFinished);
  EXPECT_GT(g.counters.path_error_max_m, 0.0);
  EXPECT_LT(g.counters.path_error_max_m, safety_.max_path_error_m);
}

// Persistence: a limit below the tracking error trips only after path_error_persist_s in a row.
TEST_F(PathGuard, TripsOnlyAfterThePersistenceTime) {
  CircleParams cp;
  cp.laps = 0.15;
  cp.ramp_s = 1.5;
  const auto traj = make_circle(cp);
  safety_.max_path_error_m = 1e-9;  // every cycle is beyond it
  safety_.path_error_persist_s = 0.3;
  const GuardRun g = run(*traj, 5.0);
  const ModeChange* start = find(g, State::kRun, "started");
  const ModeChange* trip = find(g, State::kDecel, "off_path");
  ASSERT_NE(start, nullptr);
  ASSERT_NE(trip, nullptr);
  EXPECT_GE(trip->time_s - start->time_s, safety_.path_error_persist_s - 1e-9);
  EXPECT_LE(trip->time_s - start->time_s, safety_.path_error_persist_s + 2 * kPeriod);
}

// The heading alone trips it: a limit below the tracking's heading error, the position limit
// as shipped (the position never reaches it).
TEST_F(PathGuard, TripsOnTheHeadingAlone) {
  CircleParams cp;
  cp.laps = 0.15;
  cp.ramp_s = 1.5;
  const auto traj = make_circle(cp);
  safety_.max_path_heading_error_rad = 1e-5;
  const GuardRun g = run(*traj, 5.0);
  const ModeChange* trip = find(g, State::kDecel, "off_path");
  ASSERT_NE(trip, nullptr);
  EXPECT_LT(trip->path_error_m, safety_.max_path_error_m);
  EXPECT_GT(trip->path_heading_error_rad, safety_.max_path_heading_error_rad);
}

// A first start in mid-trajectory (join: nearest, a process restarted beside its path): the
// platform at rest beside a reference at cruise speed. The trajectory clock ramps from the
// platform's speed (docs/safety.md), so the platform is not left behind: no trip, a bounded error.
TEST_F(PathGuard, AStartInMidTrajectoryRampsTheClockAndStaysOnThePath) {
  CircleParams cp;
  cp.laps = 0.5;
  const auto traj = make_circle(cp);
  safety_.start.join = StartJoin::kNearest;
  const GuardRun g = run(*traj, 25.0, 40.0);
  ASSERT_GT(g.first_run_trajectory_time_s, 39.0);
  EXPECT_EQ(g.counters.off_path_trips, 0);
  EXPECT_EQ(g.counters.clock_ramps, 1);
  EXPECT_LT(g.max_true_error_m, 0.10);
}

TEST(PathGuardConfig, LimitsBelowTheStartGateAreRefused) {
  SafetyParams p;
  std::string err;
  EXPECT_TRUE(p.IsValid(&err)) << err;
  p.max_path_error_m = 0.4;  // < start.max_position_error_m 0.5
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("max_path_error_m"), std::string::npos) << err;
  p = SafetyParams{};
  p.max_path_heading_error_rad = 0.3;  // < start.max_heading_error_rad 0.35
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("max_path_heading_error_rad"), std::string::npos) << err;
  p = SafetyParams{};
  p.path_error_persist_s = -1.0;
  EXPECT_FALSE(p.IsValid(&err));
  EXPECT_NE(err.find("path_error_persist_s"), std::string::npos) << err;
}

}  // namespace
}  // namespace skid
