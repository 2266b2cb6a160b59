#include "skid-sim/sim_loop.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/signals.hpp"

namespace skid {

namespace {

double ramp_to_zero(double v, double step) {
  return v > 0.0 ? std::max(0.0, v - step) : std::min(0.0, v + step);
}

protocol::SequenceFilter::Params filter_params(const SimProcessParams& sp) {
  protocol::SequenceFilter::Params fp;
  fp.restart_timeout_ns = static_cast<uint64_t>(sp.sequence_restart_timeout_s * 1e9);
  return fp;
}

int every(double rate_hz, double of_hz) {
  return std::max(1, static_cast<int>(std::lround(rate_hz / of_hz)));
}

}  // namespace

SimLoop::SimLoop(const AppConfig& config, const Trajectory& traj, Plant* plant,
                 const SimSockets& io, const SimOptions& opt)
    : config_(config),
      sp_(config.simulator),
      traj_(traj),
      plant_(plant),
      io_(io),
      opt_(opt),
      dt_s_(1.0 / config.plant.loop_rate_hz),
      period_ns_(static_cast<int64_t>(1e9 * dt_s_ + 0.5)),
      wheel_every_(every(config.plant.loop_rate_hz, config.simulator.wheel_rate_hz)),
      log_every_(every(config.plant.loop_rate_hz, opt.log_rate_hz)),
      timer_(period_ns_),
      cmd_filter_(filter_params(config.simulator)) {}

void SimLoop::receive_commands() {
  // Newest valid command (older ones in the socket are read and dropped).
  const int64_t read_ns = opt_.commands_csv ? rt::now_ns() : 0;
  io_.sock->drain([&](const uint8_t* p, std::size_t n, int64_t rx, const auto&) {
    protocol::WheelCommandMessage m;
    protocol::RejectReason r = protocol::decode(p, n, &m, sp_.limits, io_.auth_key());
    if (r == protocol::RejectReason::kNone) r = cmd_filter_.check(m.sequence, static_cast<uint64_t>(rx));
    s_.cmd_counts.add(r);
    if (r != protocol::RejectReason::kNone) return;
    const double now_plant = plant_->time_s();
    if (s_.have_cmd) {
      s_.max_cmd_gap_s = std::max(s_.max_cmd_gap_s, now_plant - last_cmd_s_);
      // While driving (the previous command was RUN): what the daemon's cycle time looks like
      // from the platform. Start-up solves happen outside RUN.
      if (last_cmd_.mode == protocol::CommandMode::kRun)
        s_.max_run_gap_s = std::max(s_.max_run_gap_s, now_plant - last_cmd_s_);
    }
    // How many wheel samples behind the newest sent one the command was computed from: small
    // when the daemon uses the newest sample, large if it worked through a backlog.
    if (wheel_seq_ > 0 && m.mode == protocol::CommandMode::kRun) {
      const long lag = static_cast<long>(static_cast<uint32_t>(wheel_seq_ - 1u - m.wheel_sequence));
      if (lag < (1L << 30)) {
        s_.max_wheel_seq_lag = std::max(s_.max_wheel_seq_lag, lag);
        if (lag > 100) ++s_.commands_lagging_100;
      }
    }
    if (opt_.commands_csv) log_command(m, rx, read_ns);
    last_cmd_ = m;
    s_.have_cmd = true;
    s_.last_cmd_mode = m.mode;
    last_cmd_s_ = now_plant;
    const int mi = static_cast<int>(m.mode);
    if (mi >= 1 && mi <= 3) ++s_.mode_count[mi];
    if (m.mode == protocol::CommandMode::kRun && s_.first_run_plant_s < 0.0) {
      s_.first_run_plant_s = now_plant;
      s_.first_run_trajectory_s = m.trajectory_time_s;
    }
  }, 1024);
}

void SimLoop::log_command(const protocol::WheelCommandMessage& m, int64_t rx_ns, int64_t read_ns) {
  // The measured side speeds of m.wheel_sequence, if it is among the last kSentWheels sent.
  const uint32_t back = wheel_seq_ - 1u - m.wheel_sequence;
  const bool known = wheel_seq_ > 0 && back < kSentWheels;
  const double* meas = sent_side_[m.wheel_sequence % kSentWheels];
  const Pose& x = plant_->true_pose();
  const ReferenceSample ref = traj_.sample(std::clamp(m.trajectory_time_s, 0.0, traj_.duration_s()));
  // %.17g: setpoints and trajectory time round-trip exactly (the rate check compares them).
  std::fprintf(opt_.commands_csv, "%lld,%lld,%llu,%u,%s,%.17g,%.17g,%.17g,%u,%u,", static_cast<long long>(rx_ns),
               static_cast<long long>(read_ns), static_cast<unsigned long long>(m.sender_time_ns), m.sequence, protocol::to_string(m.mode),
               m.right_rad_s, m.left_rad_s, m.trajectory_time_s, m.pose_sequence, m.wheel_sequence);
  if (known) std::fprintf(opt_.commands_csv, "%.17g,%.17g,", meas[0], meas[1]);
  else std::fputs(",,", opt_.commands_csv);
  std::fprintf(opt_.commands_csv, "%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", plant_->time_s(), x(0), x(1), x(2),
               ref.pose(0), ref.pose(1), ref.pose(2));
}

void SimLoop::step() {
  const bool timed_out = plant_->time_s() - last_cmd_s_ > sp_.command_timeout_s;
  const bool run = s_.have_cmd && !timed_out && last_cmd_.mode == protocol::CommandMode::kRun;
  if (s_.have_cmd && timed_out && !braking_) ++s_.command_timeouts;
  braking_ = !run;
  if (run) {
    setpoint_ = WheelSpeeds(last_cmd_.right_rad_s, last_cmd_.left_rad_s);
    // Below 0 forward only (a DECEL ramps below u_min), below -u_max bidirectional.
    const WheelSpeeds lo = config_.ocp.u_lower().cwiseMin(0.0);
    if (last_cmd_.right_rad_s < lo(0) || last_cmd_.left_rad_s < lo(1) ||
        last_cmd_.right_rad_s > config_.ocp.u_max(0) + 1e-9 ||
        last_cmd_.left_rad_s > config_.ocp.u_max(1) + 1e-9)
      ++s_.commands_out_of_bounds;
  } else {
    const double step = sp_.brake_decel_rad_s2 * dt_s_;
    setpoint_ = WheelSpeeds(ramp_to_zero(setpoint_(0), step), ramp_to_zero(setpoint_(1), step));
    ++s_.braking_cycles;
  }
  plant_->set_command(setpoint_);
  plant_->step();
  ++s_.steps;
  const double t = plant_->time_s();

  if (s_.steps % wheel_every_ == 0) {
    protocol::WheelSpeedsMessage w;
    w.sequence = wheel_seq_++;
    w.wheel_rad_s = plant_->measure_wheel_speeds();
    w.sample_time_ns = plant_to_ns(t);
    w.sender_time_ns = static_cast<uint64_t>(rt::now_ns());
    const protocol::SideSpeeds side = protocol::side_speeds(w);
    sent_side_[w.sequence % kSentWheels][0] = side.right_rad_s;
    sent_side_[w.sequence % kSentWheels][1] = side.left_rad_s;
    const std::size_t n = protocol::encode(w, out_, sizeof out_, io_.auth_key());
    if (io_.sock->send_to(out_, n, io_.wheel)) ++s_.wheel_sent;
    else ++s_.send_errors;
  }
  send_poses(t, run);
  // Scored while the controller drives (RUN commands arriving), not while braking.
  if (s_.first_run_plant_s >= 0.0 && run) score(t);
}

void SimLoop::send_poses(double t, bool run) {
  VslamFix fix;
  while (plant_->poll_vslam(&fix)) {
    if (opt_.pose_gap_at_s >= 0.0 && t >= opt_.pose_gap_at_s && t < opt_.pose_gap_at_s + opt_.pose_gap_s) {
      ++s_.poses_withheld;  // simulated VSLAM outage
      continue;
    }
    protocol::PoseMessage pm;
    pm.sequence = pose_seq_++;
    pm.x_m = fix.pose(0);
    pm.y_m = fix.pose(1);
    pm.alpha_rad = fix.pose(2);
    pm.capture_time_ns = plant_to_ns(fix.capture_time_s);
    pm.sender_time_ns = static_cast<uint64_t>(rt::now_ns());
    const std::size_t n = protocol::encode(pm, out_, sizeof out_, io_.auth_key());
    if (io_.sock->send_to(out_, n, io_.pose)) ++s_.pose_sent;
    else ++s_.send_errors;
    // Tracking against the measured pose: the fix against the reference at its capture.
    if (s_.first_run_plant_s >= 0.0 && run) {
      const double tr = commanded_trajectory_s(fix.capture_time_s);
      if (tr >= 0.0 && tr <= traj_.duration_s())
        s_.pos_err_meas.add((fix.pose.head<2>() - traj_.sample(tr).pose.head<2>()).norm());
    }
    last_fix_ = fix.pose;
    have_fix_ = true;
  }
}

void SimLoop::score(double t) {
  ++s_.tracked_steps;
  const double tr = commanded_trajectory_s(t), tc = clock_trajectory_s(t);
  s_.final_schedule_lag_s = tc - tr;
  s_.max_schedule_lag_s = std::max(s_.max_schedule_lag_s, s_.final_schedule_lag_s);
  const Pose& x = plant_->true_pose();
  if (tc >= 0.0 && tc <= traj_.duration_s())
    s_.pos_err_clock.add((x.head<2>() - traj_.sample(tc).pose.head<2>()).norm());
  if (tr < 0.0 || tr > traj_.duration_s()) return;
  const ReferenceSample ref = traj_.sample(tr);
  const double pe = (x.head<2>() - ref.pose.head<2>()).norm();
  const double he = std::abs(wrap_angle(x(2) - ref.pose(2)));
  const double ve = std::abs(plant_->true_rate().head<2>().norm() - std::abs(ref.speed_mps));
  s_.pos_err.add(pe);
  s_.head_err.add(he);
  s_.vel_err.add(ve);
  if (opt_.log_csv && s_.steps % log_every_ == 0) {
    const WheelSpeeds wt = plant_->true_wheel_speeds();
    const double pem = have_fix_ ? (last_fix_.head<2>() - ref.pose.head<2>()).norm() : 0.0;
    std::fprintf(opt_.log_csv,
                 "%.4f,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%s,%d,"
                 "%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f\n",
                 t, tr, ref.pose(0), ref.pose(1), ref.pose(2), x(0), x(1), x(2), last_fix_(0),
                 last_fix_(1), last_fix_(2), setpoint_(0), setpoint_(1),
                 protocol::to_string(last_cmd_.mode), braking_ ? 1 : 0, wt(0), wt(1), pe, pem, he, ve,
                 tc, tc - tr);
  }
}

void SimLoop::run() {
  rt::prefault_stack();
  t0_ns_ = rt::now_ns() + period_ns_;
  timer_.start(t0_ns_);
  const int64_t end_ns = opt_.duration_s > 0.0 ? t0_ns_ + static_cast<int64_t>(opt_.duration_s * 1e9) : 0;
  while (stop_signal() == 0) {
    const int64_t deadline = timer_.wait();
    const int64_t c0 = rt::now_ns();
    if (end_ns && deadline >= end_ns) break;
    receive_commands();
    // Catch up with real time: one plant step per elapsed deadline (skipped ones included).
    const long due = (deadline - t0_ns_) / period_ns_ + 1;
    while (s_.steps < due) step();
    ++s_.cycles;
    s_.cycle_hist.add(1e-3 * static_cast<double>(rt::now_ns() - c0));
  }
  s_.cmd_counts.count[static_cast<int>(protocol::RejectReason::kForeignSender)] +=
      static_cast<uint64_t>(io_.sock->foreign_dropped());
}

}  // namespace skid
