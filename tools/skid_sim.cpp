// skid-sim: the simulated low-level controller (Beckhoff loop) and platform as a process.
// Receives WHEEL_COMMAND, runs skid::Plant in real time (absolute deadlines, plant.loop_rate_hz),
// sends WHEEL_SPEEDS at simulator.wheel_rate_hz and POSE as the plant's VSLAM delivers fixes
// (noise, latency, dropouts). Without a valid RUN command for simulator.command_timeout_s it
// brakes. Tracking is scored against the configured trajectory with time 0 = the arrival of the
// daemon's first RUN command (the daemon starts its trajectory clock at its first RUN command).
#include <algorithm>
#include <atomic>
#include <boost/asio/io_context.hpp>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>

#include "cli.hpp"
#include "daemon_io.hpp"
#include "rt.hpp"
#include "skid/config.hpp"
#include "skid/metrics.hpp"
#include "skid/plant.hpp"
#include "skid/protocol.hpp"
#include "udp.hpp"
#include "skid_version.hpp"

namespace {
using namespace skid;

std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal.store(sig); }

Pose offset_pose(const Pose& start, const Pose& offset) {
  const double c = std::cos(start(2)), s = std::sin(start(2));
  return Pose(start(0) + c * offset(0) - s * offset(1), start(1) + s * offset(0) + c * offset(1),
              start(2) + offset(2));
}

double ramp_to_zero(double v, double step) {
  return v > 0.0 ? std::max(0.0, v - step) : std::min(0.0, v + step);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skid-sim: simulated low-level controller and platform over UDP"};
  skid::add_version_flag(app, "skid-sim");
  std::vector<std::string> config_files;
  double duration_s = -1.0;
  std::string summary_path, log_path;
  double log_rate_hz = 100.0;
  bool check_only = false;
  double pose_gap_at_s = -1.0, pose_gap_s = 0.0;
  app.add_option("--config", config_files,
                 "YAML config (repeatable, applied in order; default config/skid-sim.yaml)");
  app.add_option("--duration-s", duration_s, "run this long, then exit (0: until SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--summary-json", summary_path, "tracking table and counters on exit");
  app.add_option("--log-csv", log_path, "CSV log of the run");
  app.add_option("--log-rate-hz", log_rate_hz, "CSV rows per second (default 100)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--check-config", check_only, "validate the configuration and exit");
  app.add_option("--pose-gap-at-s", pose_gap_at_s, "test: stop sending POSE at this time [s]");
  app.add_option("--pose-gap-s", pose_gap_s, "test: ... for this long [s] (VSLAM outage)")
      ->check(CLI::NonNegativeNumber);
  if (const int rc = parse_flags(app, argc, argv); rc >= 0) return rc;

  SkidConfig config;
  std::string error;
  if (const int rc = load_config_or_report("skid-sim", config_files,
                                           default_config_path("skid-sim.yaml"), &config))
    return rc;
  std::unique_ptr<Trajectory> traj;
  if (const int rc = make_trajectory_or_report("skid-sim", config, &traj)) return rc;
  if (check_only) {
    std::printf("skid-sim: configuration OK\n");
    return 0;
  }
  const SimProcessParams& sp = config.simulator;
  if (duration_s < 0.0) duration_s = sp.duration_s;

  std::FILE* log = nullptr;
  if (!log_path.empty()) {
    log = std::fopen(log_path.c_str(), "w");
    if (!log) {
      std::fprintf(stderr, "skid-sim: cannot write %s\n", log_path.c_str());
      return kExitNoInput;
    }
    static char logbuf[1 << 20];
    std::setvbuf(log, logbuf, _IOFBF, sizeof logbuf);  // large buffer: rare writes from the loop
    std::fprintf(log,
                 "time_s,ref_time_s,ref_x,ref_y,ref_alpha,true_x,true_y,true_alpha,meas_x,meas_y,"
                 "meas_alpha,cmd_right,cmd_left,mode,braking,wheel_right,wheel_left,pos_err_m,"
                 "pos_err_measured_m,heading_err_rad,vel_err_mps\n");
  }

  boost::asio::io_context io;
  UdpEndpoint sock(io);
  boost::asio::ip::udp::endpoint pose_ep, wheel_ep;
  if (!sock.open(sp.bind_address, static_cast<uint16_t>(sp.command_port), sp.allowed_senders, &error) ||
      !UdpEndpoint::make_endpoint(sp.pose_address, static_cast<uint16_t>(sp.pose_port), &pose_ep, &error) ||
      !UdpEndpoint::make_endpoint(sp.wheel_address, static_cast<uint16_t>(sp.wheel_port), &wheel_ep, &error)) {
    std::fprintf(stderr, "skid-sim: %s\n", error.c_str());
    return kExitOsErr;
  }

  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);

  rt::RtSettings rs;
  rs.fifo_priority = sp.realtime.fifo_priority;
  rs.cpu = sp.realtime.cpu_affinity;
  rs.lock_memory = sp.realtime.lock_memory;
  const rt::RtResult rr = rt::apply_rt_settings(rs);
  if (!rr.messages.empty()) std::fprintf(stderr, "skid-sim: real-time settings degraded:\n%s", rr.messages.c_str());

  const Pose start = offset_pose(traj->sample(0.0).pose, config.sim.initial_offset);
  std::unique_ptr<Plant> plant;
  try {
    plant = std::make_unique<Plant>(config.plant, start);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "skid-sim: invalid configuration: %s\n", e.what());
    return kExitConfig;
  }

  const double dt_s = 1.0 / config.plant.loop_rate_hz;
  const int64_t period_ns = static_cast<int64_t>(1e9 * dt_s + 0.5);
  const int wheel_every = std::max(1, static_cast<int>(std::lround(config.plant.loop_rate_hz / sp.wheel_rate_hz)));
  const int log_every = std::max(1, static_cast<int>(std::lround(config.plant.loop_rate_hz / log_rate_hz)));

  protocol::SequenceFilter::Params fp;
  fp.restart_timeout_ns = static_cast<uint64_t>(sp.sequence_restart_timeout_s * 1e9);
  protocol::SequenceFilter cmd_filter(fp);
  protocol::RejectCounters cmd_counts;
  long mode_count[4] = {0, 0, 0, 0};

  // Statistics.
  ErrorStats pos_err, pos_err_meas, head_err, vel_err;
  LatencyHistogram cycle_hist(100000);
  long cycles = 0, braking_cycles = 0, command_timeouts = 0, commands_out_of_bounds = 0;
  double max_cmd_gap_s = 0.0, max_run_gap_s = 0.0;
  double first_run_plant_s = -1.0;  // trajectory time 0 (plant clock)
  long tracked_steps = 0;
  long poses_withheld = 0;
  long max_wheel_seq_lag = 0;
  long commands_lagging_100 = 0;  // RUN commands > 100 wheel samples behind
  long steps = 0, pose_sent = 0, wheel_sent = 0, send_errors = 0;

  protocol::WheelCommandMessage last_cmd;
  bool have_cmd = false;
  double last_cmd_s = -1e300;  // plant clock of the newest valid command
  bool braking = true;
  WheelSpeeds setpoint = WheelSpeeds::Zero();
  Pose last_fix = Pose::Zero();
  bool have_fix = false;
  uint32_t pose_seq = 0, wheel_seq = 0;
  uint8_t out[protocol::kMaxMessageSize];

  rt::prefault_stack();
  const int64_t t0_ns = rt::now_ns() + period_ns;
  rt::PeriodicTimer timer(period_ns);
  timer.start(t0_ns);
  auto plant_to_ns = [&](double t_s) { return static_cast<uint64_t>(t0_ns + static_cast<int64_t>(t_s * 1e9)); };
  const int64_t end_ns = duration_s > 0.0 ? t0_ns + static_cast<int64_t>(duration_s * 1e9) : 0;
  std::fprintf(stderr, "skid-sim: commands on %s:%d, pose -> %s:%d, wheel speeds -> %s:%d, %s\n",
               sp.bind_address.c_str(), sp.command_port, sp.pose_address.c_str(), sp.pose_port,
               sp.wheel_address.c_str(), sp.wheel_port, traj->name().c_str());

  while (g_signal.load(std::memory_order_relaxed) == 0) {
    const int64_t deadline = timer.wait();
    const int64_t c0 = rt::now_ns();
    if (end_ns && deadline >= end_ns) break;

    // Newest valid command (older ones in the socket are read and dropped).
    sock.drain([&](const uint8_t* p, std::size_t n, int64_t rx, const auto&) {
      protocol::WheelCommandMessage m;
      protocol::RejectReason r = protocol::decode(p, n, &m, sp.limits);
      if (r == protocol::RejectReason::kNone) r = cmd_filter.check(m.sequence, static_cast<uint64_t>(rx));
      cmd_counts.add(r);
      if (r != protocol::RejectReason::kNone) return;
      const double now_plant = plant->time_s();
      if (have_cmd) {
        max_cmd_gap_s = std::max(max_cmd_gap_s, now_plant - last_cmd_s);
        // While driving (the previous command was RUN): what the daemon's cycle time looks like
        // from the platform. Start-up solves happen outside RUN.
        if (last_cmd.mode == protocol::CommandMode::kRun)
          max_run_gap_s = std::max(max_run_gap_s, now_plant - last_cmd_s);
      }
      // How many wheel samples behind the newest sent one the command was computed from: small
      // when the daemon uses the newest sample, large if it worked through a backlog.
      if (wheel_seq > 0 && m.mode == protocol::CommandMode::kRun) {
        const long lag = static_cast<long>(static_cast<uint32_t>(wheel_seq - 1u - m.wheel_sequence));
        if (lag < (1L << 30)) {
          max_wheel_seq_lag = std::max(max_wheel_seq_lag, lag);
          if (lag > 100) ++commands_lagging_100;
        }
      }
      last_cmd = m;
      have_cmd = true;
      last_cmd_s = now_plant;
      const int mi = static_cast<int>(m.mode);
      if (mi >= 1 && mi <= 3) ++mode_count[mi];
      if (m.mode == protocol::CommandMode::kRun && first_run_plant_s < 0.0) first_run_plant_s = now_plant;
    }, 1024);

    // Catch up with real time: one plant step per elapsed deadline (skipped ones included).
    const long due = (deadline - t0_ns) / period_ns + 1;
    while (steps < due) {
      const bool timed_out = plant->time_s() - last_cmd_s > sp.command_timeout_s;
      const bool run = have_cmd && !timed_out && last_cmd.mode == protocol::CommandMode::kRun;
      if (have_cmd && timed_out && !braking) ++command_timeouts;
      braking = !run;
      if (run) {
        setpoint = WheelSpeeds(last_cmd.right_rad_s, last_cmd.left_rad_s);
        if (last_cmd.right_rad_s < 0.0 || last_cmd.left_rad_s < 0.0 ||
            last_cmd.right_rad_s > config.ocp.u_max(0) + 1e-9 ||
            last_cmd.left_rad_s > config.ocp.u_max(1) + 1e-9)
          ++commands_out_of_bounds;
      } else {
        const double step = sp.brake_decel_rad_s2 * dt_s;
        setpoint = WheelSpeeds(ramp_to_zero(setpoint(0), step), ramp_to_zero(setpoint(1), step));
        ++braking_cycles;
      }
      plant->set_command(setpoint);
      plant->step();
      ++steps;
      const double t = plant->time_s();

      if (steps % wheel_every == 0) {
        protocol::WheelSpeedsMessage w;
        w.sequence = wheel_seq++;
        const std::array<double, 4> meas = plant->measure_wheel_speeds();
        w.wheel_rad_s = meas;
        w.sample_time_ns = plant_to_ns(t);
        w.sender_time_ns = static_cast<uint64_t>(rt::now_ns());
        const std::size_t n = protocol::encode(w, out, sizeof out);
        if (sock.send_to(out, n, wheel_ep)) ++wheel_sent;
        else ++send_errors;
      }
      VslamFix fix;
      while (plant->poll_vslam(&fix)) {
        if (pose_gap_at_s >= 0.0 && t >= pose_gap_at_s && t < pose_gap_at_s + pose_gap_s) {
          ++poses_withheld;  // simulated VSLAM outage
          continue;
        }
        protocol::PoseMessage pm;
        pm.sequence = pose_seq++;
        pm.x_m = fix.pose(0);
        pm.y_m = fix.pose(1);
        pm.alpha_rad = fix.pose(2);
        pm.capture_time_ns = plant_to_ns(fix.capture_time_s);
        pm.sender_time_ns = static_cast<uint64_t>(rt::now_ns());
        const std::size_t n = protocol::encode(pm, out, sizeof out);
        if (sock.send_to(out, n, pose_ep)) ++pose_sent;
        else ++send_errors;
        // Tracking against the measured pose: the fix against the reference at its capture.
        if (first_run_plant_s >= 0.0 && run) {
          const double tr = fix.capture_time_s - first_run_plant_s;
          if (tr >= 0.0 && tr <= traj->duration_s())
            pos_err_meas.add((fix.pose.head<2>() - traj->sample(tr).pose.head<2>()).norm());
        }
        last_fix = fix.pose;
        have_fix = true;
      }

      // Scored while the controller drives (RUN commands arriving), not while braking.
      if (first_run_plant_s >= 0.0 && run) {
        ++tracked_steps;
        const double tr = t - first_run_plant_s;
        if (tr >= 0.0 && tr <= traj->duration_s()) {
          const ReferenceSample ref = traj->sample(tr);
          const Pose& x = plant->true_pose();
          const double pe = (x.head<2>() - ref.pose.head<2>()).norm();
          const double he = std::abs(wrap_angle(x(2) - ref.pose(2)));
          const double ve = std::abs(plant->true_rate().head<2>().norm() - std::abs(ref.speed_mps));
          pos_err.add(pe);
          head_err.add(he);
          vel_err.add(ve);
          if (log && steps % log_every == 0) {
            const WheelSpeeds wt = plant->true_wheel_speeds();
            const double pem = have_fix ? (last_fix.head<2>() - ref.pose.head<2>()).norm() : 0.0;
            std::fprintf(log,
                         "%.4f,%.4f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%s,%d,"
                         "%.5f,%.5f,%.5f,%.5f,%.5f,%.5f\n",
                         t, tr, ref.pose(0), ref.pose(1), ref.pose(2), x(0), x(1), x(2),
                         last_fix(0), last_fix(1), last_fix(2), setpoint(0), setpoint(1),
                         protocol::to_string(last_cmd.mode), braking ? 1 : 0, wt(0), wt(1), pe,
                         pem, he, ve);
          }
        }
      }
    }
    ++cycles;
    cycle_hist.add(1e-3 * static_cast<double>(rt::now_ns() - c0));
  }
  if (log) std::fclose(log);

  const long foreign = sock.foreign_dropped();
  cmd_counts.count[static_cast<int>(protocol::RejectReason::kForeignSender)] += static_cast<uint64_t>(foreign);
  std::fprintf(stderr,
               "skid-sim: %ld steps (%.1f s), commands %s, run %ld hold %ld stop %ld, braking %ld "
               "steps, position error rms %.4f m max %.4f m (against ground truth)\n",
               steps, plant->time_s(), cmd_counts.to_string().c_str(), mode_count[1], mode_count[2],
               mode_count[3], braking_cycles, pos_err.rms(), pos_err.max());
  if (!summary_path.empty()) {
    const double ran_s = static_cast<double>(tracked_steps) * dt_s;
    std::string j = "{\"trajectories\": [{\n";
    j += "  \"name\": " + json_string(traj->name()) + ",\n";
    j += "  \"cycles\": " + std::to_string(pos_err.count()) + ",\n";
    j += "  \"position_error_m\": " + json_error_stats(pos_err) + ",\n";
    j += "  \"position_error_measured_m\": " + json_error_stats(pos_err_meas) + ",\n";
    j += "  \"heading_error_rad\": " + json_error_stats(head_err) + ",\n";
    j += "  \"velocity_error_mps\": " + json_error_stats(vel_err) + ",\n";
    j += "  \"cycle_time_us\": " + json_latency(cycle_hist) + ",\n";
    j += "  \"share_under_1ms\": " + json_number(cycle_hist.share_under(1000.0)) + ",\n";
    j += "  \"commands_out_of_bounds\": " + std::to_string(commands_out_of_bounds) + ",\n";
    j += "  \"trajectory_duration_s\": " + json_number(traj->duration_s()) + ",\n";
    j += "  \"tracked_s\": " + json_number(std::min(ran_s, traj->duration_s())) + "\n";
    j += "}],\n";
    j += "\"simulator\": {\n";
    j += "  \"plant_time_s\": " + json_number(plant->time_s()) + ",\n";
    j += "  \"steps\": " + std::to_string(steps) + ",\n";
    j += "  \"loop_cycles\": " + std::to_string(cycles) + ",\n";
    j += "  \"overruns\": " + std::to_string(timer.overruns()) + ",\n";
    j += "  \"skipped_deadlines\": " + std::to_string(timer.skipped()) + ",\n";
    j += "  \"first_run_time_s\": " + json_number(first_run_plant_s) + ",\n";
    j += "  \"commands\": " + json_counts(cmd_counts) + ",\n";
    j += "  \"commands_by_mode\": {\"run\": " + std::to_string(mode_count[1]) + ", \"hold\": " +
         std::to_string(mode_count[2]) + ", \"stop\": " + std::to_string(mode_count[3]) + "},\n";
    j += "  \"last_command_mode\": " + json_string(have_cmd ? protocol::to_string(last_cmd.mode) : "none") + ",\n";
    j += "  \"max_command_gap_s\": " + json_number(max_cmd_gap_s) + ",\n";
    j += "  \"max_run_command_gap_s\": " + json_number(max_run_gap_s) + ",\n";
    j += "  \"max_wheel_seq_lag\": " + std::to_string(max_wheel_seq_lag) + ",\n";
    j += "  \"commands_lagging_100_samples\": " + std::to_string(commands_lagging_100) + ",\n";
    j += "  \"command_timeouts\": " + std::to_string(command_timeouts) + ",\n";
    j += "  \"braking_steps\": " + std::to_string(braking_cycles) + ",\n";
    j += "  \"pose_sent\": " + std::to_string(pose_sent) + ",\n";
    j += "  \"poses_withheld\": " + std::to_string(poses_withheld) + ",\n";
    j += "  \"wheel_speeds_sent\": " + std::to_string(wheel_sent) + ",\n";
    j += "  \"send_errors\": " + std::to_string(send_errors) + ",\n";
    const Pose& x = plant->true_pose();
    j += "  \"final_pose\": [" + json_number(x(0)) + ", " + json_number(x(1)) + ", " + json_number(x(2)) + "],\n";
    j += "  \"final_wheel_speeds\": [" + json_number(plant->true_wheel_speeds()(0)) + ", " +
         json_number(plant->true_wheel_speeds()(1)) + "],\n";
    j += "  \"exit_reason\": " + json_string(g_signal.load() ? "signal" : "duration") + "\n";
    j += "}}\n";
    if (!write_text_file(summary_path, j, &error)) {
      std::fprintf(stderr, "skid-sim: %s\n", error.c_str());
      return kExitNoInput;
    }
  }
  return 0;
}
