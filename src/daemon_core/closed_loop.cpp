#include "daemon_core/closed_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "skid/plant.hpp"
#include "skid/se2.hpp"

namespace skid {

const char* closed_loop_csv_header() {
  return "trajectory,time_s,ref_x,ref_y,ref_alpha,true_x,true_y,true_alpha,meas_x,meas_y,meas_alpha,"
         "cmd_right,cmd_left,wheel_right,wheel_left,pos_err_m,pos_err_measured_m,"
         "heading_err_rad,vel_err_mps,solve_us,cycle_us,status,fallback,slip_radius_scale,"
         "slip_icr_expansion,slip_lateral_gain,ref_time_s,mode\n";
}

namespace {

// No VSLAM fix by then: the run cannot start (a broken plant or sensor configuration).
constexpr double kMaxFirstFixWaitS = 5.0;
// Simulated time a run may go on after its schedule (recoveries, a stop at the end) before it is
// cut off as never finishing.
constexpr double kOverrunAllowanceS = 60.0;

// The plant as the daemon's intake sees it: each plant step's wheel speeds and every fix that
// is due go into the core with their times (the daemon clock is simulated time here).
class PlantFeed {
 public:
  PlantFeed(Plant* plant, double plant_dt_s, DaemonCore* core)
      : plant_(plant), plant_dt_s_(plant_dt_s), core_(core) {}
  // Steps the plant up to the control instant `t_s` (the core sees data up to then).
  void advance_to(double t_s) {
    while (plant_->time_s() + 0.5 * plant_dt_s_ < t_s) step();
  }

 private:
  void step() {
    plant_->step();
    core_->on_wheels(plant_->time_s(), plant_->measure_wheel_speeds(), wheel_seq_++);
    VslamFix fix;
    while (plant_->poll_vslam(&fix))
      core_->on_pose(fix.delivery_time_s, fix.capture_time_s, fix.pose, pose_seq_++);
  }
  Plant* plant_;
  double plant_dt_s_;
  DaemonCore* core_;
  uint32_t wheel_seq_ = 0, pose_seq_ = 0;
};

// Each cycle's command and tracking against the plant's truth, from the first RUN command on.
class Recorder {
 public:
  Recorder(const SkidConfig& config, const Trajectory& trajectory, std::FILE* log,
           ClosedLoopResult* res)
      : ocp_(config.ocp), traj_(trajectory), log_(log), res_(*res),
        control_dt_s_(1.0 / config.sim.control_rate_hz) {}
  bool started() const { return started_; }
  double time_since_start_s(double now_s) const { return now_s - first_run_s_; }

  void add(double now_s, const CycleResult& r, double cycle_us, const Plant& plant,
           const DaemonCore& core) {
    if (!started_) {
      if (r.state != State::kRun) return;
      started_ = true;
      first_run_s_ = now_s;
      res_.init_solve_time_us = r.solve.solve_time_us;
      res_.init_iterations = r.solve.iterations;
    }
    ++res_.cycles;
    res_.cycle_time_us.add(cycle_us);
    if (r.mode_changed && r.change.to == State::kRun) check_run_entry(now_s, r, core);
    check_command(r, core.wheel_speeds(), core);
    track(now_s, r, cycle_us, plant, core);
  }

 private:
  // RUN only inside the start gate: the estimate (what the gate compares) against the reference
  // at the trajectory time RUN joins.
  void check_run_entry(double now_s, const CycleResult& r, const DaemonCore& core) {
    ++res_.run_entries;
    const Estimator& est = core.estimator();
    const Pose p = est.has_pose() ? est.estimate(now_s) : Pose::Constant(std::nan(""));
    const Pose ref = traj_.sample(r.trajectory_time_s).pose;
    const double pos = (p.head<2>() - ref.head<2>()).norm();
    const double head = std::abs(wrap_angle(p(2) - ref(2)));
    res_.run_entry_position_error_m = std::max(res_.run_entry_position_error_m, std::isfinite(pos) ? pos : 1e300);
    res_.run_entry_heading_error_rad = std::max(res_.run_entry_heading_error_rad, std::isfinite(head) ? head : 1e300);
  }

  void check_command(const CycleResult& r, const WheelSpeeds& measured, const DaemonCore& core) {
    const bool sends_run = wire_mode(r.state) == protocol::CommandMode::kRun;
    const WheelSpeeds& u = r.command;
    if (!u.allFinite()) ++res_.non_finite;
    if (sends_run && u.allFinite()) {
      const WheelSpeeds from =
          last_sent_run_ ? last_cmd_ : WheelSpeeds(measured.cwiseMax(ocp_.u_lower()).cwiseMin(ocp_.u_max));
      const double step = (u - from).cwiseAbs().maxCoeff();
      res_.max_stream_rate_rad_s2 = std::max(res_.max_stream_rate_rad_s2, step / control_dt_s_);
      if (!last_sent_run_) res_.first_command_step_rad_s = std::max(res_.first_command_step_rad_s, step);
    }
    if (r.state == State::kRun && core.has_mission()) {
      const WheelFloor& floor = core.controller().wheel_floor();
      const WheelSpeeds lo1 = floor.at(r.trajectory_time_s + ocp_.stage_dt_s);
      const WheelSpeeds lo0 = floor.at(r.trajectory_time_s);
      for (int i = 0; i < 2; ++i) {
        if (u(i) < lo1(i) - 1e-9 || u(i) > ocp_.u_max(i) + 1e-9) ++res_.commands_out_of_bounds;
        if (r.solved && !r.initialised) {
          const double u0 = std::clamp(measured(i), lo0(i), ocp_.u_max(i));
          res_.max_command_rate_rad_s2 = std::max(
              res_.max_command_rate_rad_s2, std::abs(r.planned(i) - u0) / ocp_.stage_dt_s);
        }
      }
    } else if (r.state == State::kDecel) {
      for (int i = 0; i < 2; ++i)  // the ramp goes towards 0 and never past it
        if (std::abs(u(i)) > std::abs(last_cmd_(i)) + 1e-12 || u(i) * last_cmd_(i) < 0.0)
          ++res_.commands_out_of_bounds;
    }
    if (r.solved && !r.initialised) {
      res_.qp_iterations += r.solve.qp.iterations;
      res_.qp_max_res_stationarity = std::max(res_.qp_max_res_stationarity, r.solve.qp.res_stationarity);
      res_.qp_max_res_primal = std::max(res_.qp_max_res_primal, r.solve.qp.res_primal);
      res_.qp_max_mu = std::max(res_.qp_max_mu, r.solve.qp.mu);
    }
    last_sent_run_ = sends_run;
    last_cmd_ = u;
  }

  void track(double now_s, const CycleResult& r, double cycle_us, const Plant& plant,
             const DaemonCore& core) {
    const double t = time_since_start_s(now_s);
    const ReferenceSample ref = traj_.sample(r.trajectory_time_s);
    const Pose& truth = plant.true_pose();
    const Estimator& est = core.estimator();
    const Pose meas = est.has_pose() ? est.estimate(now_s) : Pose(truth);
    const double pos_err = (truth.head<2>() - ref.pose.head<2>()).norm();
    const double pos_err_meas = (meas.head<2>() - ref.pose.head<2>()).norm();
    const double head_err = std::abs(wrap_angle(truth(2) - ref.pose(2)));
    const double vel_err = std::abs(plant.true_rate().head<2>().norm() - std::abs(ref.speed_mps));
    res_.position_error_m.add(pos_err);
    if (est.has_pose()) res_.position_error_measured_m.add(pos_err_meas);
    res_.heading_error_rad.add(head_err);
    res_.velocity_error_mps.add(vel_err);
    const double along = std::cos(ref.pose(2)) * (truth(0) - ref.pose(0)) +
                         std::sin(ref.pose(2)) * (truth(1) - ref.pose(1));
    res_.along_track_error_sum_m += along;
    if (t >= ClosedLoopResult::kSettleS) {
      res_.position_error_settled_m.add(pos_err);
      res_.velocity_error_settled_mps.add(vel_err);
      res_.along_track_error_settled_sum_m += along;
    }
    if (!log_) return;
    const WheelSpeeds wt = plant.true_wheel_speeds();
    const ModelSlip slip = est.model_slip();
    std::fprintf(log_,
                 "%s,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,"
                 "%.5f,%.5f,%.5f,%.5f,%.1f,%.1f,%s,%d,%.5f,%.4f,%.4f,%.4f,%s\n",
                 res_.name.c_str(), t, ref.pose(0), ref.pose(1), ref.pose(2), truth(0), truth(1),
                 truth(2), meas(0), meas(1), meas(2), r.command(0), r.command(1), wt(0), wt(1),
                 pos_err, pos_err_meas, head_err, vel_err, r.solved ? r.solve.solve_time_us : 0.0,
                 cycle_us, r.solved ? to_string(r.solve.status) : "none", r.fallback ? 1 : 0,
                 slip.radius_scale, slip.icr_expansion, slip.lateral_slip_gain,
                 r.trajectory_time_s, to_string(r.state));
  }

  const OcpParams& ocp_;
  const Trajectory& traj_;
  std::FILE* log_;
  ClosedLoopResult& res_;
  double control_dt_s_;
  bool started_ = false;
  double first_run_s_ = 0.0;
  bool last_sent_run_ = false;
  WheelSpeeds last_cmd_ = WheelSpeeds::Zero();
};

// A run ends when the core has finished the trajectory, after sim.duration_s of RUN time (and
// the time a bidirectional start waited for its heading), when an off-path stop is latched
// (nothing moves again), or when it overruns its schedule by kOverrunAllowanceS.
bool run_over(const SkidConfig& config, const Trajectory& trajectory, const DaemonCore& core,
              const Recorder& rec, double now_s, double control_dt_s) {
  if (core.finished()) return true;
  const double waited_s = static_cast<double>(core.counters().align_wait_cycles) * control_dt_s;
  const double limit_s =
      config.sim.duration_s > 0.0 ? config.sim.duration_s : trajectory.duration_s() + kOverrunAllowanceS;
  if (!rec.started()) return now_s > limit_s;
  if (core.state() == State::kStop && std::strcmp(core.hold_reason(), "off_path") == 0) return true;
  return rec.time_since_start_s(now_s) >= limit_s + waited_s - 0.5 * control_dt_s;
}

void fill_end_of_run(const DaemonCore& core, ClosedLoopResult* res) {
  const CoreCounters& c = core.counters();
  res->fallbacks = c.fallbacks;
  res->ff_outside_cycles = c.reference_outside_cycles;
  res->ff_excess_max_rad_s = c.reference_excess_max_rad_s;
  res->align_wait_cycles = c.align_wait_cycles;
  res->run_cycles = c.run_cycles;
  res->mode_changes = core.mode_changes();
  res->mode_changes_dropped = core.mode_changes_dropped();
  res->gate = gate_summary(core);
  res->final_state = core.state();
  const EstimatorReport report = core.estimator_report();
  res->fixes_used = report.fixes_used;
  res->fixes_rejected = report.fixes_rejected;
  res->longest_gated_run = report.longest_gated_run;
  res->longest_gated_run_s = report.longest_gated_run_s;
  res->gate_resets = report.gate_resets;
  res->slip = report.model_slip;
  res->fix_noise_std = Vec2(report.fix_noise_m, report.fix_noise_rad);
  const Estimator& e = core.estimator();
  if (e.has_pose()) {  // the live filter (a run that ended in STOP has restarted it)
    res->pose_std = e.covariance().diagonal().head<3>().cwiseSqrt();
    res->fix_bias = e.fix_bias();
  }
}

}  // namespace

ClosedLoopResult run_closed_loop(const SkidConfig& config, const SafetyParams& safety,
                                 const Trajectory& trajectory, std::FILE* log) {
  using Clock = std::chrono::steady_clock;  // measurement only: never feeds back into the loop
  ClosedLoopResult res;
  res.name = trajectory.name();
  SafetyParams params = safety;
  params.control_rate_hz = config.sim.control_rate_hz;
  DaemonCore core(config.platform, config.ocp, config.solver, config.estimator, params, trajectory);
  if (!core.ok(&res.error)) return res;
  // sim.initial_offset is expressed in the reference's start frame.
  Plant plant(config.plant, se2_compose(trajectory.sample(0.0).pose, config.sim.initial_offset));
  PlantFeed feed(&plant, 1.0 / config.plant.loop_rate_hz, &core);
  Recorder rec(config, trajectory, log, &res);
  res.gate_max_position_error_m = params.start.max_position_error_m;
  res.gate_max_heading_error_rad = core.max_heading_error_rad();
  const double control_dt_s = 1.0 / params.control_rate_hz;
  for (long k = 1;; ++k) {
    feed.advance_to(static_cast<double>(k) * control_dt_s);
    const double now_s = plant.time_s();
    const auto start = Clock::now();
    const CycleResult r = core.cycle(now_s);
    const double cycle_us = std::chrono::duration<double, std::micro>(Clock::now() - start).count();
    plant.set_command(r.command);
    rec.add(now_s, r, cycle_us, plant, core);
    if (!rec.started() && !core.estimator().has_pose() && now_s >= kMaxFirstFixWaitS) {
      res.error = "no VSLAM fix within 5 s of start";
      return res;
    }
    if (run_over(config, trajectory, core, rec, now_s, control_dt_s)) break;
  }
  fill_end_of_run(core, &res);
  if (!rec.started())
    res.error = std::string("never started: ") + core.hold_reason() +
                (res.gate.last_reason.empty() ? "" : " (" + res.gate.last_reason + ")");
  return res;
}

ClosedLoopResult run_closed_loop(const AppConfig& config, const Trajectory& trajectory,
                                 std::FILE* log) {
  return run_closed_loop(config, safety_params(config), trajectory, log);
}

}  // namespace skid
