// The daemon's intake of sender-reported ages and pose quality, end to end through the core:
// the estimator sees capture = receive - reported age (bounded to [0, 1] s), so a pose that is
// 100 ms old on arrival is compensated against a moving truth; low-quality poses are dropped.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "daemon_core/core.hpp"
#include "support/daemon_feed.hpp"
#include "runtime/daemon_io.hpp"
#include "skid/config.hpp"

namespace skid {
namespace {

constexpr double kRate = 100.0;
constexpr double kDt = 1.0 / kRate;

// One daemon core with its intake and a perfect platform on the reference.
struct Rig {
  void make() {
    cfg_.daemon.control_rate_hz = kRate;
    CircleParams cp;
    cp.laps = 0.05;
    cp.ramp_s = 1.0;
    traj_ = make_circle(cp);
    core_ = std::make_unique<DaemonCore>(cfg_.platform, cfg_.ocp, cfg_.solver, cfg_.estimator,
                                         safety_params(cfg_), *traj_);
    std::string err;
    ASSERT_TRUE(core_->ok(&err)) << err;
    intake_ = std::make_unique<PacketIntake>(cfg_.daemon, core_.get());
  }
  // The truth moves along the reference with the core's trajectory clock (a perfect platform).
  Pose truth_at(double trajectory_time_s) const { return traj_->sample(std::max(0.0, trajectory_time_s)).pose; }
  WheelSpeeds wheels_at(double trajectory_time_s) const {
    return core_->controller().feed_forward(std::max(0.0, trajectory_time_s));
  }
  // One cycle at now_: wheel speeds (fresh), and every 5th cycle a pose that the sender captured
  // `age_s` before sending with `reported_age_s` in its header.
  CycleResult cycle(double age_s, double reported_age_s, double quality = 1.0) {
    const double tr = core_->trajectory_time_s();
    last_tr_ = tr;
    const uint64_t send_ns = static_cast<uint64_t>(now_ * 1e9);
    const int64_t reported_ns = static_cast<int64_t>(std::llround(reported_age_s * 1e9));
    // Wheel speeds fresh (age 0); the pose with the reported age (negative: capture after send).
    feed_.make(seq_, send_ns, truth_at(tr), wheels_at(tr));
    intake_->wheel_packet(feed_.wheel, feed_.wheel_n, static_cast<int64_t>(send_ns), now_);
    if (k_++ % 5 == 0) {
      feed_.make(seq_, send_ns, truth_at(tr - age_s), wheels_at(tr), reported_ns, quality);
      intake_->pose_packet(feed_.pose, feed_.pose_n, static_cast<int64_t>(send_ns), now_);
      last_pose_rx_ = now_;
    }
    ++seq_;
    const CycleResult r = core_->cycle(now_);
    now_ += kDt;
    return r;
  }
  // Runs the core into RUN and on for `cycles`; returns the largest position error of the
  // estimate against the truth at each cycle (after `settle` cycles).
  double run(double age_s, double reported_age_s, int cycles = 400, int settle = 100) {
    double worst = 0.0;
    for (int i = 0; i < cycles; ++i) {
      const CycleResult r = cycle(age_s, reported_age_s);
      if (i == 20) {
        EXPECT_EQ(r.state, State::kRun);
      }
      if (i < settle || r.state != State::kRun) continue;
      const Pose est = core_->estimator().estimate(now_ - kDt);
      const Pose tru = truth_at(last_tr_);
      worst = std::max(worst, std::hypot(est(0) - tru(0), est(1) - tru(1)));
    }
    return worst;
  }

  AppConfig cfg_;
  std::unique_ptr<Trajectory> traj_;
  std::unique_ptr<DaemonCore> core_;
  std::unique_ptr<PacketIntake> intake_;
  test::Feed feed_;
  double now_ = 20.0, last_pose_rx_ = 0.0, last_tr_ = 0.0;
  uint32_t seq_ = 1;
  long k_ = 0;
};

TEST(DaemonIntake, CaptureTimeIsReceiveTimeMinusTheReportedAge) {
  Rig t;
  t.make();
  for (int i = 0; i < 30; ++i) t.cycle(0.1, 0.1);
  EXPECT_NEAR(t.core_->estimator().last_fix_capture_s(), t.last_pose_rx_ - 0.1, 1e-6);
}

TEST(DaemonIntake, AReportedAgeAboveOneSecondIsClampedToOneSecond) {
  Rig t;
  t.make();
  for (int i = 0; i < 30; ++i) t.cycle(1.0, 5.0);
  EXPECT_NEAR(t.core_->estimator().last_fix_capture_s(), t.last_pose_rx_ - 1.0, 1e-6);
}

TEST(DaemonIntake, ACaptureTimeAfterTheSendTimeCountsAsAgeZero) {
  Rig t;
  t.make();
  for (int i = 0; i < 30; ++i) t.cycle(0.0, -0.05);
  EXPECT_NEAR(t.core_->estimator().last_fix_capture_s(), t.last_pose_rx_, 1e-6);
}

// 100 ms old poses of a platform moving at up to ~0.3 m/s: compensated, the estimate matches the
// truth about as closely as with fresh poses; taken as fresh (the sender reports no age), it lags
// by ~0.1 s of motion. Measured: 0.30 mm compensated, 0.19 mm with fresh poses, 25 mm lagging;
// bounds 1 mm (about 3x) and a lag at least 10x the compensated error.
TEST(DaemonIntake, A100MsOldPoseIsCompensatedAgainstAMovingTruth) {
  Rig t;
  t.make();
  const double compensated = t.run(0.1, 0.1);
  Rig fresh;
  fresh.make();
  const double fresh_err = fresh.run(0.0, 0.0);
  Rig ignored;
  ignored.make();
  const double lagging = ignored.run(0.1, 0.0);
  EXPECT_LT(compensated, 0.001) << "compensated estimate error [m]";
  EXPECT_LT(fresh_err, 0.001) << "estimate error with fresh poses [m]";
  EXPECT_GT(lagging, 10.0 * compensated) << "the rig tells a compensated pose from a lagging one";
}

TEST(DaemonIntake, AValidLowQualityPoseIsIgnoredAndCounted) {
  Rig t;
  t.cfg_.daemon.min_pose_quality = 0.5;
  t.make();
  for (int i = 0; i < 50; ++i) {
    const CycleResult r = t.cycle(0.0, 0.0, /*quality=*/0.3);
    EXPECT_EQ(r.state, State::kWaitData) << "no pose of sufficient quality yet";
  }
  EXPECT_EQ(t.intake_->low_quality_poses(), 10);
  EXPECT_EQ(t.intake_->pose_counts().accepted(), 10u) << "valid datagrams: accepted by the decoder";
  EXPECT_EQ(t.core_->counters().pose_samples, 0);
  CycleResult r;
  for (int i = 0; i < 10 && r.state != State::kRun; ++i) r = t.cycle(0.0, 0.0, /*quality=*/0.6);
  EXPECT_EQ(r.state, State::kRun);
  EXPECT_EQ(t.intake_->low_quality_poses(), 10);
}

}  // namespace
}  // namespace skid
