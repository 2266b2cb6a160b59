// The real-time path does not allocate after start-up: packet intake (decode, sequence filter,
// newest-sample buffers) always, and the whole control cycle with the allocation-free RTI
// backend (Ipopt allocates inside its own call, which DESIGN section 3 accepts).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <new>

#include "core.hpp"
#include "daemon_io.hpp"
#include "skid/config.hpp"
#include "skid/protocol.hpp"

namespace {
std::atomic<long> g_allocs{0};
}

void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace skid {
namespace {

struct Feed {
  uint8_t pose[protocol::kMaxMessageSize], wheel[protocol::kMaxMessageSize], junk[protocol::kMaxMessageSize];
  std::size_t pose_n = 0, wheel_n = 0;
  void make(uint32_t seq, uint64_t now_ns, const Pose& x, const WheelSpeeds& u) {
    protocol::PoseMessage pm;
    pm.sequence = seq;
    pm.sender_time_ns = now_ns;
    pm.capture_time_ns = now_ns;
    pm.x_m = x(0);
    pm.y_m = x(1);
    pm.alpha_rad = x(2);
    pose_n = protocol::encode(pm, pose, sizeof pose);
    protocol::WheelSpeedsMessage wm;
    wm.sequence = seq;
    wm.sender_time_ns = now_ns;
    wm.sample_time_ns = now_ns;
    wm.wheel_rad_s = {u(1), u(0), u(0), u(1)};
    wheel_n = protocol::encode(wm, wheel, sizeof wheel);
    std::memcpy(junk, wheel, wheel_n);
    junk[25] ^= 0x5A;  // bad CRC
  }
};

class AllocTest : public ::testing::Test {
 protected:
  void make(SolverBackend backend) {
    cfg_.solver.backend = backend;
    cfg_.daemon.control_rate_hz = 100.0;
    traj_ = make_trajectory(cfg_.trajectory, &err_);
    ASSERT_TRUE(traj_) << err_;
    core_ = std::make_unique<DaemonCore>(cfg_.platform, cfg_.ocp, cfg_.solver, cfg_.estimator,
                                         safety_params(cfg_), *traj_);
    intake_ = std::make_unique<PacketIntake>(cfg_.daemon, core_.get());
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
    return core_->cycle(t);
  }
  SkidConfig cfg_;
  std::string err_;
  std::unique_ptr<Trajectory> traj_;
  std::unique_ptr<DaemonCore> core_;
  std::unique_ptr<PacketIntake> intake_;
  Feed feed_;
  long k_ = 0;
};

TEST_F(AllocTest, PacketIntakeNeverAllocates) {
  make(SKID_WITH_IPOPT ? SolverBackend::kIpopt : SolverBackend::kRti);  // (any backend)
  const long before = g_allocs.load();
  for (int i = 0; i < 500; ++i) {
    const double t = 1.0 + 0.001 * i;
    feed_.make(static_cast<uint32_t>(i), static_cast<uint64_t>(t * 1e9), Pose::Zero(), WheelSpeeds::Zero());
    intake_->wheel_packet(feed_.wheel, feed_.wheel_n, static_cast<int64_t>(t * 1e9), t);
    intake_->pose_packet(feed_.pose, feed_.pose_n, static_cast<int64_t>(t * 1e9), t);
    intake_->wheel_packet(feed_.junk, feed_.wheel_n, static_cast<int64_t>(t * 1e9), t);
    intake_->wheel_packet(feed_.wheel, feed_.wheel_n, static_cast<int64_t>(t * 1e9), t);  // duplicate
  }
  EXPECT_EQ(g_allocs.load() - before, 0);
  EXPECT_EQ(intake_->wheel_counts().accepted(), 500u);
  EXPECT_EQ(intake_->wheel_counts()[protocol::RejectReason::kBadCrc], 500u);
  EXPECT_EQ(intake_->wheel_counts()[protocol::RejectReason::kDuplicate], 500u);
  EXPECT_EQ(intake_->pose_counts().accepted(), 500u);
}

TEST_F(AllocTest, ControlCycleWithTheRtiBackendNeverAllocates) {
  make(SolverBackend::kRti);
  if (!core_->ok(&err_)) GTEST_SKIP() << "RTI backend not available: " << err_;
  for (int i = 0; i < 30 && core_->state() != State::kRun; ++i) cycle(true, false);
  ASSERT_EQ(core_->state(), State::kRun);
  for (int i = 0; i < 20; ++i) cycle(i % 5 == 0, false);  // warm-up
  const long before = g_allocs.load();
  long fallbacks = 0;
  for (int i = 0; i < 300; ++i) {
    const CycleResult r = cycle(i % 5 == 0, i % 7 == 0);
    EXPECT_EQ(r.state, State::kRun);
    fallbacks += r.fallback;
  }
  EXPECT_EQ(g_allocs.load() - before, 0) << "allocations in 300 control cycles";
  EXPECT_EQ(fallbacks, 0);
}

}  // namespace
}  // namespace skid
