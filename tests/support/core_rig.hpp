// A DaemonCore under test and what feeds it, as a gtest fixture base: the daemon tests derive their
// fixtures from it so that building the core and feeding it samples is written once. It feeds the
// core in one of two ways:
// - perfect sensors (sensor_cycle): the platform exactly on the reference at a trajectory time,
//   moved by a pose offset, its wheels at the reference's feed-forward speeds; simulated time
//   advances by the control period;
// - a plant in the loop (plant_period and its parts): the simulated platform's wheel samples and
//   VSLAM fixes into the core on the daemon clock (the plant's time plus clock_offset_s_), one
//   cycle, the command back to the plant, the plant's steps of one control period.
#pragma once
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "app_config/app_config.hpp"
#include "daemon_core/core.hpp"
#include "daemon_core/mission.hpp"
#include "skid/config.hpp"
#include "skid/model.hpp"
#include "skid/plant.hpp"

namespace skid::test {

// Fixture is the gtest base: ::testing::Test, or TestWithParam<T> for a parameterised suite.
template <class Fixture = ::testing::Test>
class CoreRigOn : public Fixture {
 protected:
  // The control period follows the rate the core runs at, so the simulated time, the plant's
  // steps and the core agree on it.
  double period_s() const { return 1.0 / safety_.control_rate_hz; }

  // The core on `trajectory` (which must outlive it), with cfg_ and safety_ as they are now.
  void make_core(const Trajectory& trajectory) {
    core_ = std::make_unique<DaemonCore>(cfg_.platform, cfg_.ocp, cfg_.solver, cfg_.estimator,
                                         safety_, trajectory);
    expect_ok();
  }
  void make_core() { make_core(*traj_); }
  // The core with `first` as its start-up mission.
  void make_core(std::unique_ptr<Mission> first) {
    core_ = std::make_unique<DaemonCore>(cfg_.platform, cfg_.ocp, cfg_.solver, cfg_.estimator,
                                         safety_, std::move(first));
    expect_ok();
  }
  // The simulated platform at rest at `start`; a control period is as many of its steps as fit.
  void make_plant(const PlantParams& p, const Pose& start) {
    plant_ = std::make_unique<Plant>(p, start);
    plant_steps_ = static_cast<int>(std::lround(p.loop_rate_hz * period_s()));
  }

  // Perfect sensors, one cycle at now_: the reference pose of trajectory time t_ref moved by
  // `offset`, the reference's wheel speeds on all four wheels (none when !wheels), a pose every
  // pose_every_-th cycle that has one (none when !pose), as a VSLAM slower than the loop
  // delivers them.
  CycleResult sensor_cycle(double t_ref, const Pose& offset, bool wheels = true, bool pose = true) {
    const ReferenceSample ref = traj_->sample(t_ref);
    if (wheels) {
      const WheelSpeeds u = Model(cfg_.platform).wheel_speeds(ref.speed_mps, ref.yaw_rate_radps);
      core_->on_wheels(now_, {u(1), u(0), u(0), u(1)}, wheel_seq_++);  // FL, FR, RR, RL
    }
    if (pose && n_++ % pose_every_ == 0)
      core_->on_pose(now_, now_, ref.pose + offset, pose_seq_++);
    const CycleResult r = core_->cycle(now_);
    now_ += period_s();
    return r;
  }
  // The same on the reference at the core's own trajectory time: the platform tracking perfectly.
  CycleResult sensor_cycle(const Pose& offset = Pose::Zero(), bool wheels = true,
                           bool pose = true) {
    return sensor_cycle(core_->trajectory_time_s(), offset, wheels, pose);
  }

  // The daemon clock while the plant runs.
  double plant_now() const { return plant_->time_s() + clock_offset_s_; }
  // The plant's newest wheel sample into the core.
  void plant_wheels() { core_->on_wheels(plant_now(), plant_->measure_wheel_speeds(), wheel_seq_++); }
  // The fixes the plant delivered since the last poll into the core, each as fix_seen makes it;
  // with cycle_each a cycle after each fix, so that every fix reaches the estimator (the core keeps
  // the newest sample only).
  void plant_fixes(bool cycle_each = false) {
    VslamFix fix;
    while (plant_->poll_vslam(&fix)) {
      core_->on_pose(plant_now(), fix.capture_time_s + clock_offset_s_, fix_seen(fix), pose_seq_++);
      if (cycle_each) plant_command();
    }
  }
  // One cycle on the daemon clock, `seen` shown the result while the plant is as the cycle saw
  // it, then the command to the plant: the cycle's when RUN goes on the wire, else zero (what the
  // platform's drive does on HOLD and STOP).
  template <class Seen>
  CycleResult plant_command(Seen&& seen) {
    const CycleResult r = core_->cycle(plant_now());
    seen(r);
    plant_->set_command(wire_mode(r.state) == protocol::CommandMode::kRun ? r.command
                                                                          : WheelSpeeds::Zero());
    return r;
  }
  CycleResult plant_command() {
    return plant_command([](const CycleResult&) {});
  }
  // One control period with the plant in the loop: its wheel sample (none when !wheels) and fixes
  // in, one cycle, `seen`, the command out, then the plant's steps of the period.
  template <class Seen>
  CycleResult plant_period(bool wheels, Seen&& seen) {
    if (wheels) plant_wheels();
    plant_fixes();
    const CycleResult r = plant_command(std::forward<Seen>(seen));
    for (int i = 0; i < plant_steps_; ++i) plant_->step();
    return r;
  }
  CycleResult plant_period(bool wheels = true) {
    return plant_period(wheels, [](const CycleResult&) {});
  }
  // What the core receives of a fix: the fix as measured unless a test displaces it.
  virtual Pose fix_seen(const VslamFix& fix) { return fix.pose; }

  AppConfig cfg_;
  SafetyParams safety_;
  std::unique_ptr<Trajectory> traj_;
  std::unique_ptr<DaemonCore> core_;
  std::unique_ptr<Plant> plant_;
  int plant_steps_ = 1;
  double clock_offset_s_ = 0.0;  // daemon clock - plant time
  double now_ = 10.0;            // the daemon clock with perfect sensors
  int pose_every_ = 5;
  uint32_t wheel_seq_ = 0, pose_seq_ = 0;
  long n_ = 0;  // perfect-sensor cycles with a pose so far

 private:
  void expect_ok() {
    std::string err;
    ASSERT_TRUE(core_->ok(&err)) << err;
  }
};

using CoreRig = CoreRigOn<>;

}  // namespace skid::test
