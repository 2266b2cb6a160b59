// The daemon's cycle (DaemonCore) in closed loop with the simulated platform, in simulated time:
// every millisecond the plant steps, its wheel speeds and due VSLAM fixes go into the core as the
// intake would hand them over, and the core's command goes back to the plant. Unlike skid-eval's
// loop (src/sim.cpp) this is the code skid-nmpcd runs: the mode logic, the start gate, the rate
// limit and the estimator's slip handed to the controller (docs/estimation.md, "Offset-free
// tracking").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "core.hpp"
#include "daemon_io.hpp"
#include "skid/feasibility.hpp"
#include "skid/plant.hpp"

namespace skid {
namespace {

struct DaemonLoop {
  double rms_m = 0.0, max_m = 0.0;  // position error against the reference, RUN cycles
  long run_cycles = 0;
  bool finished = false;
  ModelSlip slip;  // handed to the controller at the end
};

// The shipped configuration on `plant` (control rate 1 kHz = the plant's loop rate): the loop
// runs until FINISHED or the trajectory's duration plus 20 s.
DaemonLoop run_daemon_on_plant(const PlantParams& plant_params) {
  AppConfig cfg;
  std::string err;
  ReferencePrep prep;
  const std::unique_ptr<Trajectory> traj =
      make_reference(cfg.platform, cfg.ocp, cfg.trajectory, &prep, &err);
  EXPECT_TRUE(traj) << err;
  DaemonLoop out;
  if (!traj) return out;
  DaemonCore core(cfg.platform, cfg.ocp, cfg.solver, cfg.estimator, safety_params(cfg), *traj);
  EXPECT_TRUE(core.ok(&err)) << err;
  if (!core.ok(&err)) return out;
  Plant plant(plant_params, traj->sample(0.0).pose);
  EXPECT_EQ(plant_params.loop_rate_hz, cfg.daemon.control_rate_hz);  // one cycle per plant step
  uint32_t wheel_seq = 0, pose_seq = 0;
  double se = 0.0;
  const long max_steps = static_cast<long>((traj->duration_s() + 20.0) * plant_params.loop_rate_hz);
  for (long k = 0; k < max_steps && !core.finished(); ++k) {
    plant.step();
    const double t = plant.time_s();
    core.on_wheels(t, plant.measure_wheel_speeds(), wheel_seq++);
    VslamFix fix;
    while (plant.poll_vslam(&fix)) core.on_pose(fix.delivery_time_s, fix.capture_time_s, fix.pose, pose_seq++);
    const CycleResult r = core.cycle(t);
    plant.set_command(r.command);
    if (r.state != State::kRun) continue;
    const double e = (plant.true_pose().head<2>() - traj->sample(r.trajectory_time_s).pose.head<2>()).norm();
    se += e * e;
    out.max_m = std::max(out.max_m, e);
    ++out.run_cycles;
  }
  out.rms_m = out.run_cycles > 0 ? std::sqrt(se / static_cast<double>(out.run_cycles)) : 0.0;
  out.finished = core.finished();
  out.slip = core.estimator().model_slip();
  return out;
}

// The mismatched plant of docs/estimation.md (wheel radius 0.48 m, ICR expansion 1.5, lateral
// slip 0.15) on the shipped lemniscate: with the estimator's slip in the controller's model the
// daemon tracks it like the nominal plant; with the nominal slip the model's yaw rate is 1.5 x the
// plant's and the error is several times larger.
TEST(DaemonClosedLoop, TracksAMismatchedPlantWithTheEstimatedSlip) {
  PlantParams pp;
  pp.wheel_radius_m = 0.48;
  pp.icr_expansion = 1.5;
  pp.lateral_slip_gain = 0.15;
  const DaemonLoop r = run_daemon_on_plant(pp);
  std::printf("[measured] daemon on the mismatched plant: RMS %.2f cm, max %.2f cm over %ld RUN "
              "cycles; slip handed to the controller: radius scale %.4f, ICR expansion %.3f, "
              "lateral %.3f\n", 100.0 * r.rms_m, 100.0 * r.max_m, r.run_cycles,
              r.slip.radius_scale, r.slip.icr_expansion, r.slip.lateral_slip_gain);
  EXPECT_TRUE(r.finished);
  EXPECT_GT(r.run_cycles, 200000);  // the whole lemniscate ran
  // Measured: RMS 0.32 cm (max 1.28 cm) with the estimator's slip; 1.89 cm (max 2.76 cm) with
  // the nominal slip handed to the controller instead. The bound sits between, 2.4x from each.
  EXPECT_LT(r.rms_m, 0.008);
  EXPECT_NEAR(r.slip.icr_expansion, 1.5, 0.05);
}

}  // namespace
}  // namespace skid
