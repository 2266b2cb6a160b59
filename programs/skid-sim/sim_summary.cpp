#include "skid-sim/sim_summary.hpp"

#include <algorithm>

#include "runtime/signals.hpp"

namespace skid {

Json sim_summary(const SimLoop& loop, const Plant& plant, const Trajectory& traj) {
  const SimStats& s = loop.stats();
  const double ran_s = static_cast<double>(s.tracked_steps) * loop.dt_s();
  Json t;
  t["name"] = traj.name();
  t["cycles"] = s.pos_err.count();
  t["position_error_m"] = json_error_stats(s.pos_err);
  // position_error_m: against the commanded trajectory time; _sim_clock_m: against the
  // simulator's clock since the first RUN (the figure before the WHEEL_COMMAND carried it).
  t["position_error_sim_clock_m"] = json_error_stats(s.pos_err_clock);
  t["schedule_lag_s"] = Json{{"max", s.max_schedule_lag_s}, {"final", s.final_schedule_lag_s}};
  t["position_error_measured_m"] = json_error_stats(s.pos_err_meas);
  t["heading_error_rad"] = json_error_stats(s.head_err);
  t["velocity_error_mps"] = json_error_stats(s.vel_err);
  t["cycle_time_us"] = json_latency(summarize(s.cycle_hist));
  t["share_under_1ms"] = s.cycle_hist.share_under(1000.0);
  t["commands_out_of_bounds"] = s.commands_out_of_bounds;
  t["trajectory_duration_s"] = traj.duration_s();
  t["tracked_s"] = std::min(ran_s, traj.duration_s());

  Json m;
  m["plant_time_s"] = plant.time_s();
  m["steps"] = s.steps;
  m["loop_cycles"] = s.cycles;
  m["overruns"] = loop.timer().overruns();
  m["skipped_deadlines"] = loop.timer().skipped();
  m["first_run_time_s"] = s.first_run_plant_s;
  m["first_run_trajectory_time_s"] = s.first_run_trajectory_s;
  m["commands"] = json_counts(s.cmd_counts);
  m["commands_by_mode"] = Json{{"run", s.mode_count[1]}, {"hold", s.mode_count[2]}, {"stop", s.mode_count[3]}};
  m["last_command_mode"] = s.have_cmd ? protocol::to_string(s.last_cmd_mode) : "none";
  m["max_command_gap_s"] = s.max_cmd_gap_s;
  m["max_run_command_gap_s"] = s.max_run_gap_s;
  m["max_wheel_seq_lag"] = s.max_wheel_seq_lag;
  m["commands_lagging_100_samples"] = s.commands_lagging_100;
  m["command_timeouts"] = s.command_timeouts;
  m["braking_steps"] = s.braking_cycles;
  m["pose_sent"] = s.pose_sent;
  m["poses_withheld"] = s.poses_withheld;
  m["wheel_speeds_sent"] = s.wheel_sent;
  m["send_errors"] = s.send_errors;
  const Pose& x = plant.true_pose();
  m["final_pose"] = Json::array({x(0), x(1), x(2)});
  m["final_wheel_speeds"] = Json::array({plant.true_wheel_speeds()(0), plant.true_wheel_speeds()(1)});
  m["exit_reason"] = stop_signal() ? "signal" : "duration";
  return Json{{"trajectories", Json::array({t})}, {"simulator", m}};
}

}  // namespace skid
