#include "skid/sim.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "skid/controller.hpp"
#include "skid/estimator.hpp"
#include "skid/plant.hpp"
#include "skid/start_alignment.hpp"

namespace skid {

const char* closed_loop_csv_header() {
  return "trajectory,time_s,ref_x,ref_y,ref_alpha,true_x,true_y,true_alpha,meas_x,meas_y,meas_alpha,"
         "cmd_right,cmd_left,wheel_right,wheel_left,pos_err_m,pos_err_measured_m,"
         "heading_err_rad,vel_err_mps,solve_us,cycle_us,status,fallback,slip_radius_scale,"
         "slip_icr_expansion,slip_lateral_gain,ref_time_s\n";
}

namespace {

bool finite(const WheelSpeeds& u) { return std::isfinite(u(0)) && std::isfinite(u(1)); }

// The start pose `offset` is expressed in the reference's start frame.
Pose offset_pose(const Pose& start, const Pose& offset) {
  const double c = std::cos(start(2)), s = std::sin(start(2));
  return Pose(start(0) + c * offset(0) - s * offset(1), start(1) + s * offset(0) + c * offset(1),
              start(2) + offset(2));
}

}  // namespace

ClosedLoopResult run_closed_loop(const SkidConfig& config, const Trajectory& trajectory,
                                 std::FILE* log) {
  using Clock = std::chrono::steady_clock;  // measurement only: never feeds back into the loop
  ClosedLoopResult res;
  res.name = trajectory.name();

  const double plant_dt_s = 1.0 / config.plant.loop_rate_hz;
  const double control_dt_s = 1.0 / config.sim.control_rate_hz;
  const double duration_s =
      config.sim.duration_s > 0.0 ? config.sim.duration_s : trajectory.duration_s();
  const OcpParams& ocp = config.ocp;

  Plant plant(config.plant, offset_pose(trajectory.sample(0.0).pose, config.sim.initial_offset));
  Estimator estimator(config.platform, config.estimator);
  const std::unique_ptr<Controller> made =
      Controller::make(config.platform, config.ocp, config.solver, trajectory, &res.error);
  if (!made) return res;
  Controller& controller = *made;

  auto side_speeds = [](const std::array<double, 4>& w) {  // FL, FR, RR, RL
    return WheelSpeeds(0.5 * (w[1] + w[2]), 0.5 * (w[0] + w[3]));
  };
  WheelSpeeds measured = WheelSpeeds::Zero();
  auto plant_cycle = [&]() {
    plant.step();
    measured = side_speeds(plant.measure_wheel_speeds());
    estimator.add_wheel_speeds(plant.time_s(), measured);
    VslamFix fix;
    while (plant.poll_vslam(&fix)) estimator.add_pose(fix.capture_time_s, fix.pose);
  };

  // Start-up: the machine stands still until the first VSLAM fix has arrived (bounded wait).
  const double max_wait_s = 5.0;
  while (!estimator.has_pose() && plant.time_s() < max_wait_s) plant_cycle();
  if (!estimator.has_pose()) {
    res.error = "no VSLAM fix within 5 s of start";
    return res;
  }
  const double t0 = plant.time_s();  // trajectory time 0

  ControllerInput in;
  in.time_s = 0.0;
  in.pose = estimator.estimate(t0);
  in.slip = estimator.model_slip();
  in.wheel_speeds = measured;
  const SolveSummary init = controller.initialise(in);
  res.init_solve_time_us = init.solve_time_us;
  res.init_iterations = init.iterations;

  // The trajectory clock (as the daemon's): it waits at 0 while a bidirectional start turns in
  // place (StartAlignment); a whole-trajectory run (duration_s 0) runs on by the wait.
  StartAlignment alignment;
  alignment.begin(ocp);
  double traj_t = 0.0, last_t = 0.0;
  long waited_cycles = 0;
  // The sent stream as the daemon limits it (docs/safety.md, "Rate limit"): the first command
  // from the measured wheel speeds, each within du * T of the one before.
  WheelSpeeds last_command = WheelSpeeds::Zero();
  bool first_command = true;
  double next_control_s = t0;
  const long max_cycles = static_cast<long>(std::ceil(duration_s / control_dt_s)) + 1;
  for (long cycle = 0; cycle < max_cycles + waited_cycles; ++cycle) {
    // Plant cycles up to this control instant (the controller sees data up to now).
    while (plant.time_s() + 0.5 * plant_dt_s < next_control_s) plant_cycle();
    const double t_now = plant.time_s();
    const double t = t_now - t0;  // since the start (the log's time_s)

    in.wheel_speeds = measured;
    const auto start = Clock::now();
    in.pose = estimator.estimate(t_now);
    in.slip = estimator.model_slip();
    if (alignment.waiting() && alignment.wait(in.pose(2), trajectory.sample(traj_t).pose(2))) {
      if (config.sim.duration_s <= 0.0) ++waited_cycles;
      ++res.align_wait_cycles;
    } else {
      traj_t += t - last_t;
    }
    last_t = t;
    in.time_s = traj_t;
    ControllerOutput out = controller.step(in);
    const WheelSpeeds u1 = out.command;  // the controller's u*_1
    if (finite(out.command)) {
      const WheelSpeeds from = first_command
                                   ? WheelSpeeds(measured.cwiseMax(ocp.u_lower()).cwiseMin(ocp.u_max))
                                   : last_command;
      out.command = ocp.rate_limited(out.command, from, control_dt_s);
      res.max_stream_rate_rad_s2 = std::max(
          res.max_stream_rate_rad_s2, (out.command - from).cwiseAbs().maxCoeff() / control_dt_s);
      last_command = out.command;
      first_command = false;
    }
    const double cycle_us =
        std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    plant.set_command(out.command);

    ++res.cycles;
    res.cycle_time_us.add(cycle_us);
    if (!finite(out.command)) ++res.non_finite;
    if (out.fallback) ++res.fallbacks;
    if (out.ff_excess_rad_s > ClosedLoopResult::kFfExcessRadS) ++res.ff_outside_cycles;
    res.ff_excess_max_rad_s = std::max(res.ff_excess_max_rad_s, out.ff_excess_rad_s);
    res.qp_iterations += out.solve.qp.iterations;
    res.qp_max_res_stationarity = std::max(res.qp_max_res_stationarity, out.solve.qp.res_stationarity);
    res.qp_max_res_primal = std::max(res.qp_max_res_primal, out.solve.qp.res_primal);
    res.qp_max_mu = std::max(res.qp_max_mu, out.solve.qp.mu);
    // The bounds: u_lower, or its release for a stop at rest (skid/wheel_floor.hpp) at u*_1's
    // stage (the command) and at stage 0 (the measured speeds, projected as the controller does).
    const WheelSpeeds lo1 = controller.wheel_floor().at(traj_t + ocp.stage_dt_s);
    const WheelSpeeds lo0 = controller.wheel_floor().at(traj_t);
    for (int i = 0; i < 2; ++i) {
      if (out.command(i) < lo1(i) - 1e-9 || out.command(i) > ocp.u_max(i) + 1e-9)
        ++res.commands_out_of_bounds;
      const double u0 = std::clamp(measured(i), lo0(i), ocp.u_max(i));
      res.max_command_rate_rad_s2 =
          std::max(res.max_command_rate_rad_s2, std::abs(u1(i) - u0) / ocp.stage_dt_s);
    }

    const ReferenceSample ref = trajectory.sample(traj_t);
    const Pose& truth = plant.true_pose();
    const double pos_err = (truth.head<2>() - ref.pose.head<2>()).norm();
    const double pos_err_meas = (in.pose.head<2>() - ref.pose.head<2>()).norm();
    const double head_err = std::abs(wrap_angle(truth(2) - ref.pose(2)));
    const double vel_err =
        std::abs(plant.true_rate().head<2>().norm() - std::abs(ref.speed_mps));
    res.position_error_m.add(pos_err);
    res.position_error_measured_m.add(pos_err_meas);
    res.heading_error_rad.add(head_err);
    res.velocity_error_mps.add(vel_err);
    if (t >= ClosedLoopResult::kSettleS) {
      res.position_error_settled_m.add(pos_err);
      res.velocity_error_settled_mps.add(vel_err);
    }
    const double along = std::cos(ref.pose(2)) * (truth(0) - ref.pose(0)) +
                         std::sin(ref.pose(2)) * (truth(1) - ref.pose(1));
    res.along_track_error_sum_m += along;
    if (t >= ClosedLoopResult::kSettleS) res.along_track_error_settled_sum_m += along;

    if (log) {
      const WheelSpeeds wt = plant.true_wheel_speeds();
      std::fprintf(log,
                   "%s,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,"
                   "%.5f,%.5f,%.5f,%.5f,%.1f,%.1f,%s,%d,%.5f,%.4f,%.4f,%.4f\n",
                   res.name.c_str(), t, ref.pose(0), ref.pose(1), ref.pose(2), truth(0), truth(1), truth(2),
                   in.pose(0), in.pose(1), in.pose(2), out.command(0), out.command(1), wt(0),
                   wt(1), pos_err, pos_err_meas, head_err, vel_err, out.solve.solve_time_us,
                   cycle_us, to_string(out.solve.status), out.fallback ? 1 : 0,
                   in.slip.radius_scale, in.slip.icr_expansion, in.slip.lateral_slip_gain, traj_t);
    }
    next_control_s += control_dt_s;
  }
  res.slip = estimator.model_slip();
  res.pose_std = estimator.covariance().diagonal().head<3>().cwiseSqrt();
  res.fix_noise_std = estimator.fix_noise_std();
  res.fixes_used = estimator.fixes_used();
  res.fixes_rejected = estimator.fixes_rejected();
  res.longest_gated_run = estimator.longest_gated_run();
  res.longest_gated_run_s = estimator.longest_gated_run_s();
  res.gate_resets = estimator.gate_resets();
  res.fix_bias = estimator.fix_bias();
  return res;
}

}  // namespace skid
