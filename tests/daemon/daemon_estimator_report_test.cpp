// The summary's and STATUS's estimator block (EstimatorReport, docs/daemon.md "Summary" and
// "Health") on a run that adapts: DaemonCore drives a simulated plant whose slip differs from the
// nominal model, a burst of displaced fixes is gated, and the run ends with the final STOP the
// loop sends at exit. The block must show the adaptation, the gated run and the learnt fix noise
// after that STOP, although the STOP restarts the estimator.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "daemon_core/core.hpp"
#include "skid-nmpcd/daemon_summary.hpp"
#include "skid/config.hpp"
#include "skid/plant.hpp"
#include "skid-nmpcd/status_text.hpp"
#include "support/core_rig.hpp"

namespace skid {
namespace {

constexpr double kRate = 100.0;  // control rate [Hz]: fewer solver calls than 1 kHz
// The displaced fixes: captured in [kBurstStart_s, kBurstStart_s + kBurst_s), 0.3 m off in x
// (30 times the configured fix noise: every one fails the gate), fewer than max_rejected_in_row.
constexpr double kBurstStart_s = 12.0, kBurst_s = 0.4, kBurstOffset_m = 0.3;

class EstimatorReportTest : public test::CoreRig {
 protected:
  void SetUp() override {
    CircleParams cp;
    cp.laps = 0.5;
    cp.ramp_s = 1.5;
    traj_ = make_circle(cp);
    safety_.control_rate_hz = kRate;
    safety_.pose_timeout_s = 0.25;  // the burst (0.4 s) runs the core on odometry alone
    safety_.odometry_limit_s = 1.0;
    // The plant: wheel radius -4 %, ICR expansion 1.5, lateral slip 0.15, VSLAM noise 2 cm
    // against the configured 1 cm (the fix noise is learnt).
    plant_p_.wheel_radius_m = 0.48;
    plant_p_.icr_expansion = 1.5;
    plant_p_.lateral_slip_gain = 0.15;
    plant_p_.vslam_position_noise_m = 0.02;
    plant_p_.vslam_heading_noise_rad = 0.003;
    plant_p_.vslam_dropout_probability = 0.0;
    plant_p_.seed = 3;
    make_core();
    make_plant(plant_p_, traj_->sample(0.0).pose);
  }

  // One control period: the plant's 1 kHz steps, the fixes delivered meanwhile into the core (on
  // the plant's clock) with a cycle at every fix, since one fix per cycle reaches the estimator
  // (newest-sample buffer); then its newest wheel sample, one cycle, its command to the plant.
  void period(bool wheels = true) {
    for (int i = 0; i < plant_steps_; ++i) {
      plant_->step();
      plant_fixes(/*cycle_each=*/true);
    }
    if (wheels) plant_wheels();
    plant_command();
  }
  // The fixes captured in the burst are displaced.
  Pose fix_seen(const VslamFix& fix) override {
    Pose z = fix.pose;
    if (fix.capture_time_s >= kBurstStart_s && fix.capture_time_s < kBurstStart_s + kBurst_s) {
      z(0) += kBurstOffset_m;
      ++displaced_;
    }
    return z;
  }

  PlantParams plant_p_;
  long displaced_ = 0;
};

TEST_F(EstimatorReportTest, CurrentAfterTheFinalStopOnARunThatAdapts) {
  const EstimatorReport initial = core_->estimator_report();
  EXPECT_FALSE(initial.has_pose);
  const double run_s = 25.0;
  while (plant_->time_s() < run_s) period();
  ASSERT_EQ(core_->state(), State::kRun) << "the run must still be going at the final STOP";
  const EstimatorReport before = core_->estimator_report();
  // The live filter, as it was before the STOP.
  const Estimator& live = core_->estimator();
  EXPECT_EQ(before.fixes_used, live.fixes_used());
  EXPECT_EQ(before.fixes_rejected, live.fixes_rejected());
  EXPECT_EQ(before.model_slip, live.model_slip());

  core_->request_stop(plant_->time_s(), "signal");  // what the loop does at exit
  EXPECT_EQ(core_->estimator().fixes_used(), 0) << "the STOP restarts the live filter";
  const EstimatorReport after = core_->estimator_report();
  DaemonSummary s;
  add_core(*core_, &s);
  const Json j = to_json(s)["estimator"];
  std::printf("estimator block after the final STOP: %s\n", j.dump().c_str());

  // The block after the STOP is the run's, not the restarted filter's initial values.
  EXPECT_TRUE(j["has_pose"].get<bool>());
  EXPECT_EQ(j["fixes_used"].get<long>(), before.fixes_used);
  EXPECT_EQ(j["fixes_rejected"].get<long>(), before.fixes_rejected);
  EXPECT_EQ(j["restarts"].get<long>(), 1);
  EXPECT_EQ(after.model_slip, before.model_slip);
  EXPECT_DOUBLE_EQ(j["fix_noise_m"].get<double>(), before.fix_noise_m);
  EXPECT_DOUBLE_EQ(j["pose_std_m"].get<double>(), before.pose_std_m);

  // And those values show what the run did. 20 fixes per second over the run after the first:
  const double fixes_expected = plant_p_.vslam_rate_hz * run_s;
  EXPECT_GT(j["fixes_used"].get<long>(), 0.9 * fixes_expected - displaced_);
  // Every displaced fix gated, in one run as long as the burst (one fix period of slack each
  // side: a consistent fix next to the burst may be gated too).
  ASSERT_GE(displaced_, 6);
  EXPECT_GE(j["fixes_rejected"].get<long>(), displaced_);
  EXPECT_GE(j["longest_gated_run"].get<long>(), displaced_);
  EXPECT_LE(j["longest_gated_run"].get<long>(), displaced_ + 2);
  const double fix_period_s = 1.0 / plant_p_.vslam_rate_hz;
  EXPECT_NEAR(j["longest_gated_run_s"].get<double>(), kBurst_s, 2.0 * fix_period_s);
  // The core ran on odometry alone for the burst less the pose timeout (and the fix latency).
  EXPECT_GT(j["odometry_s"].get<double>(), 0.5 * (kBurst_s - safety_.pose_timeout_s));
  EXPECT_LT(j["odometry_s"].get<double>(), kBurst_s);
  // The slip moved from nominal towards the plant's (ICR expansion 1.5, radius scale 0.96 less
  // the longitudinal slip), the fix noise rose from the configured 1 cm towards the plant's 2 cm.
  EXPECT_GT(j["icr_expansion"].get<double>(), 1.2);
  EXPECT_GT(j["filter_slip"]["icr_expansion"].get<double>(), 1.2);
  EXPECT_LT(j["radius_scale"].get<double>(), 0.99);
  EXPECT_GT(j["fix_noise_m"].get<double>(), 1.5 * cfg_.estimator.position_noise_m);
  EXPECT_NE(j.dump(), to_json(initial).dump());

  // STATUS carries the same numbers (the loop copies the report into its status record).
  Event e;
  e.to = core_->state();
  e.estimator = after;
  const std::string text = status_text(e);
  std::printf("STATUS=%s\n", text.c_str());
  EXPECT_NE(text.find("fixes " + std::to_string(after.fixes_used) + " gated " +
                      std::to_string(after.fixes_rejected) + " (" +
                      std::to_string(after.longest_gated_run) + " in a row"),
            std::string::npos)
      << text;
}

// The counters add up over the filters of a run: a STOP (the wheel speeds time out) restarts the
// filter, the report keeps the fixes of the one before and adds those of the new one. Every fix
// reaches an estimator (one cycle per fix) and is used or gated, so the two counters together
// are the fixes delivered.
TEST_F(EstimatorReportTest, CountersAddUpAcrossARestart) {
  while (plant_->time_s() < 6.0) period();
  ASSERT_EQ(core_->state(), State::kRun);
  ASSERT_GT(core_->estimator().fixes_used(), 0);
  while (core_->state() != State::kStop && plant_->time_s() < 7.0) period(/*wheels=*/false);
  ASSERT_EQ(core_->state(), State::kStop);
  for (int i = 0; i < 300; ++i) period();
  const long live = core_->estimator().fixes_used();
  ASSERT_GT(live, 0) << "the new filter takes fixes in STOP too";
  const EstimatorReport r = core_->estimator_report();
  EXPECT_EQ(r.fixes_used + r.fixes_rejected, static_cast<long>(pose_seq_));
  EXPECT_GT(r.fixes_used, live + 100) << "the first filter's fixes (6 s at 20 Hz) are counted";
  EXPECT_EQ(r.restarts, 1);
  EXPECT_TRUE(r.has_pose);
}

}  // namespace
}  // namespace skid
