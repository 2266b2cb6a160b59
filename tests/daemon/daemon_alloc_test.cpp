// The real-time path does not allocate after start-up: packet intake (decode, sequence filter,
// newest-sample buffers) always, and the whole control cycle with the allocation-free RTI
// backend (Ipopt allocates inside its own call, which docs/ accept for that backend), on the
// built-in trajectory and on a file trajectory. Counted with the shared counter
// (tests/support/alloc_counter.hpp: every operator new and the malloc family).
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <vector>
#include <string>

#include "support/alloc_counter.hpp"
#include "daemon_core/core.hpp"
#include "daemon_core/mission.hpp"
#include "skid-nmpcd/operator_link.hpp"
#include "support/daemon_feed.hpp"
#include "runtime/daemon_io.hpp"
#include "skid/config.hpp"
#include "skid/protocol.hpp"
#include "skid-nmpcd/solver_thread.hpp"

namespace skid {
namespace {

class AllocTest : public ::testing::Test {
 protected:
  void make(SolverBackend backend, const std::string& trajectory_file = "",
            SolverThreading threading = SolverThreading::kSync) {
    cfg_.solver.backend = backend;
    cfg_.solver.threading = threading;
    if (!trajectory_file.empty()) cfg_.trajectory.name = trajectory_file;
    cfg_.daemon.control_rate_hz = 100.0;
    traj_ = make_trajectory(cfg_.trajectory, &err_);
    ASSERT_TRUE(traj_) << err_;
    core_ = std::make_unique<DaemonCore>(cfg_.platform, cfg_.ocp, cfg_.solver, cfg_.estimator,
                                         safety_params(cfg_), *traj_);
    intake_ = std::make_unique<PacketIntake>(cfg_.daemon, core_.get());
    if (threading == SolverThreading::kAsync) {
      async_ = make_async_solver(cfg_.platform, cfg_.ocp, cfg_.solver, *traj_,
                                 cfg_.daemon.histogram_max_us, &err_);
      ASSERT_TRUE(async_) << err_;
      core_->set_async_planner(&async_->command);
    }
  }
  // One cycle of the loop: the packets of this cycle through the intake, then the core.
  CycleResult cycle(bool with_pose, bool with_junk) {
    const double t = 1.0 + 0.01 * k_;
    const int64_t ns = static_cast<int64_t>(t * 1e9);
    const ReferenceSample ref = traj_->sample(core_->trajectory_time_s());
    feed_.make(static_cast<uint32_t>(k_), static_cast<uint64_t>(ns), ref.pose,
               core_->controller().feed_forward(core_->trajectory_time_s()));
    intake_->wheel_packet(feed_.wheel, feed_.wheel_n, ns, t);
    if (with_pose) intake_->pose_packet(feed_.pose, feed_.pose_n, ns, t);
    if (with_junk) {
      intake_->wheel_packet(feed_.junk, feed_.wheel_n, ns, t);
      intake_->pose_packet(feed_.junk, 7, ns, t);
    }
    ++k_;
    const CycleResult r = core_->cycle(t);
    // async: the solver side's work of this cycle (its thread's, here in this one: counted too),
    // with a new start to adopt after a recovery.
    if (async_ && async_->worker.solve()) async_->worker.publish(t + 0.002);
    return r;
  }
  // RUN cycles (a pose every 5th, junk every 7th) counted after a warm-up; a missing backend fails.
  void expect_no_allocation_in_run_cycles() {
    ASSERT_TRUE(core_->ok(&err_)) << "RTI backend not available: " << err_;
    for (int i = 0; i < 30 && core_->state() != State::kRun; ++i) cycle(true, false);
    ASSERT_EQ(core_->state(), State::kRun);
    for (int i = 0; i < 20; ++i) cycle(i % 5 == 0, false);  // warm-up
    long fallbacks = 0, not_run = 0, fixes = 0;
    test::AllocationScope scope;
    for (int i = 0; i < 300; ++i) {
      const CycleResult r = cycle(i % 5 == 0, i % 7 == 0);
      not_run += r.state != State::kRun;
      fallbacks += r.fallback;
      // The loop copies the estimator's report into each status record.
      fixes = core_->estimator_report().fixes_used;
    }
    EXPECT_EQ(scope.count(), 0) << "allocations in 300 control cycles";
    EXPECT_GT(fixes, 0);
    EXPECT_EQ(not_run, 0);
    EXPECT_EQ(fallbacks, 0);
  }

  AppConfig cfg_;
  std::string err_;
  std::unique_ptr<Trajectory> traj_;
  std::unique_ptr<DaemonCore> core_;
  std::unique_ptr<PacketIntake> intake_;
  std::unique_ptr<AsyncSolver> async_;
  test::Feed feed_;
  long k_ = 0;
};

TEST_F(AllocTest, PacketIntakeNeverAllocates) {
  make(SKID_WITH_IPOPT ? SolverBackend::kIpopt : SolverBackend::kRti);  // (any backend)
  test::AllocationScope scope;
  for (int i = 0; i < 500; ++i) {
    const double t = 1.0 + 0.001 * i;
    feed_.make(static_cast<uint32_t>(i), static_cast<uint64_t>(t * 1e9), Pose::Zero(), WheelSpeeds::Zero());
    intake_->wheel_packet(feed_.wheel, feed_.wheel_n, static_cast<int64_t>(t * 1e9), t);
    intake_->pose_packet(feed_.pose, feed_.pose_n, static_cast<int64_t>(t * 1e9), t);
    intake_->wheel_packet(feed_.junk, feed_.wheel_n, static_cast<int64_t>(t * 1e9), t);
    intake_->wheel_packet(feed_.wheel, feed_.wheel_n, static_cast<int64_t>(t * 1e9), t);  // duplicate
  }
  EXPECT_EQ(scope.count(), 0);
  EXPECT_EQ(intake_->wheel_counts().accepted(), 500u);
  EXPECT_EQ(intake_->wheel_counts()[protocol::RejectReason::kBadCrc], 500u);
  EXPECT_EQ(intake_->wheel_counts()[protocol::RejectReason::kDuplicate], 500u);
  EXPECT_EQ(intake_->pose_counts().accepted(), 500u);
}

TEST_F(AllocTest, ControlCycleWithTheRtiBackendNeverAllocates) {
  make(SolverBackend::kRti);
  expect_no_allocation_in_run_cycles();
}

TEST_F(AllocTest, ControlCycleOnAFileTrajectoryNeverAllocates) {
  make(SolverBackend::kRti, std::string(SKID_SOURCE_DIR) + "/config/trajectories/arc_with_heading.csv");
  expect_no_allocation_in_run_cycles();
}

// The operator interface's side of the cycle (docs/operator.md, "Missions and the loop"): a
// Pause, a Resume and a preempting Start with a mission made beforehand, taken at cycle
// boundaries, and the snapshot filled every cycle: nothing allocates; the missions let go come
// back out (freed here, after the count, as the interface does off the loop).
TEST_F(AllocTest, OperatorRequestsAndSnapshotsNeverAllocate) {
  make(SolverBackend::kRti);
  ASSERT_TRUE(core_->ok(&err_)) << err_;
  for (int i = 0; i < 30 && core_->state() != State::kRun; ++i) cycle(true, false);
  ASSERT_EQ(core_->state(), State::kRun);
  std::unique_ptr<Mission> next =
      make_mission("next", *traj_, cfg_.platform, cfg_.ocp, cfg_.solver, &err_);
  ASSERT_TRUE(next) << err_;
  const auto snap = std::make_unique<LoopSnapshot>();
  std::vector<Mission*> retired;
  retired.reserve(8);
  std::vector<State> seen;
  seen.reserve(1000);
  const OperatorCommand plan[] = {OperatorCommand::kPause, OperatorCommand::kResume,
                                  OperatorCommand::kStart};
  long acked = 0;
  {
    test::AllocationScope scope;
    for (int i = 0; i < 900; ++i) {
      if (i % 300 == 0) {
        OperatorRequest q;
        q.id = static_cast<uint64_t>(i);
        q.command = plan[i / 300];
        if (q.command == OperatorCommand::kStart) q.mission = next.release();
        q.by.set("alloc test");
        core_->take_request(q);
      }
      const CycleResult r = cycle(i % 5 == 0, false);
      acked += r.acked && r.ack.accepted;
      for (Mission* m : r.retired)
        if (m) retired.push_back(m);
      core_->fill_snapshot(1.0 + 0.01 * static_cast<double>(k_), snap.get());
      seen.push_back(r.state);
    }
    EXPECT_EQ(scope.count(), 0) << "allocations in 900 cycles with operator requests";
  }
  EXPECT_EQ(acked, 3);
  EXPECT_NE(std::find(seen.begin(), seen.end(), State::kDecel), seen.end());
  EXPECT_STREQ(core_->mission()->id.c_str(), "next");
  for (Mission* m : retired) delete m;
}

// solver.threading: async: the command cycle (hand-over, plan sampling, plan-age histogram) and
// the solver side's solve and publish, with the real-time backend.
TEST_F(AllocTest, AsyncControlCycleAndSolverSideNeverAllocate) {
  make(SolverBackend::kRti, "", SolverThreading::kAsync);
  expect_no_allocation_in_run_cycles();
  EXPECT_GE(async_->worker.solves(), 300);
  EXPECT_EQ(async_->command.stale_cycles(), 0);
}

}  // namespace
}  // namespace skid
