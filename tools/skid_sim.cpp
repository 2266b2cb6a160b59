// skid-sim: the simulated low-level controller (Beckhoff loop) and platform as a process.
// Receives WHEEL_COMMAND, runs skid::Plant in real time (absolute deadlines, plant.loop_rate_hz),
// sends WHEEL_SPEEDS at simulator.wheel_rate_hz and POSE as the plant's VSLAM delivers fixes
// (noise, latency, dropouts). Without a valid RUN command for simulator.command_timeout_s it
// brakes. Tracking is scored against the configured trajectory at the trajectory time each
// WHEEL_COMMAND carries (the reference the daemon was tracking), and also against the
// simulator's clock since the first RUN command; the difference is the schedule lag.
// This file is the start-up: flags, configuration, sockets, plant; the loop is tools/sim/sim_loop.hpp,
// the summary tools/sim/sim_summary.hpp.
#include <boost/asio/io_context.hpp>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <memory>

#include "auth_key.hpp"
#include "cli.hpp"
#include "daemon_io.hpp"
#include "log.hpp"
#include "rt.hpp"
#include "signals.hpp"
#include "sim/sim_loop.hpp"
#include "sim/sim_summary.hpp"
#include "skid/config.hpp"
#include "skid/feasibility.hpp"
#include "skid/plant.hpp"
#include "udp.hpp"
#include "skid_version.hpp"

namespace {
using namespace skid;

Pose offset_pose(const Pose& start, const Pose& offset) {
  const double c = std::cos(start(2)), s = std::sin(start(2));
  return Pose(start(0) + c * offset(0) - s * offset(1), start(1) + s * offset(0) + c * offset(1),
              start(2) + offset(2));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skid-sim: simulated low-level controller and platform over UDP"};
  skid::add_version_flag(app, "skid-sim");
  std::vector<std::string> config_files;
  double duration_s = -1.0;
  std::string summary_path, log_path, commands_path;
  double log_rate_hz = 100.0;
  bool check_only = false;
  double pose_gap_at_s = -1.0, pose_gap_s = 0.0;
  app.add_option("--config", config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  app.add_option("--duration-s", duration_s,
                 "run this long, then exit (0: until SIGTERM; default simulator.duration_s)")
      ->check(bounded(0.0, 1e7));
  app.add_option("--summary-json", summary_path, "tracking table and counters on exit");
  app.add_option("--log-csv", log_path, "CSV log of the run");
  app.add_option("--log-rate-hz", log_rate_hz, "CSV rows per second")
      ->check(bounded(0.01, 100000.0))
      ->capture_default_str();
  app.add_option("--commands-csv", commands_path,
                 "CSV of every accepted WHEEL_COMMAND as received (with the measured wheel speeds "
                 "it names and the true pose)");
  app.add_flag("--check-config", check_only,
               "validate the configuration and the outputs, then exit: 0, 78 or 73");
  app.add_option("--pose-gap-at-s", pose_gap_at_s,
                 "test: stop sending POSE at this time [s] (default: never)")
      ->check(bounded(0.0, 1e7));
  app.add_option("--pose-gap-s", pose_gap_s, "test: ... for this long [s] (VSLAM outage)")
      ->check(bounded(0.0, 1e7))
      ->capture_default_str();
  app.footer(help_footer(
      {{0, "success (after SIGTERM / SIGINT or the duration; --check-config: all checks passed)"},
       {kExitUsage, "usage: unknown flag, missing value, number not finite or out of range"},
       {kExitNoInput, "a --config file (or the default) is missing, a directory or unreadable"},
       {kExitOsErr, "the sockets cannot be opened"},
       {kExitCantCreate, "--log-csv, --commands-csv or --summary-json cannot be written"},
       {kExitConfig, "invalid configuration (the message names the key)"}},
      "without --config: " + std::string(kSystemConfigDir) +
          "/skid-sim.yaml (run from the build tree: <source>/config/skid-sim.yaml); each --config "
          "is applied in order over the built-in defaults, which config/skid-sim.yaml lists"));
  if (const int rc = parse_flags(app, "skid-sim", argc, argv); rc >= 0) return rc;

  AppConfig config;
  std::string error;
  if (const int rc = load_config_or_report("skid-sim", config_files,
                                           default_config_path("skid-sim.yaml"), &config))
    return rc;
  std::unique_ptr<Trajectory> traj;
  if (const int rc = make_trajectory_or_report("skid-sim", config, &traj)) return rc;
  if (const int rc = check_outputs("skid-sim", {{"--log-csv", log_path}, {"--commands-csv", commands_path},
                                           {"--summary-json", summary_path}}))
    return rc;
  protocol::AuthKey auth_key;  // simulator.auth: a key file others can read is refused (78)
  if (!load_auth_key("simulator.auth.key_file", config.simulator.auth.key_file, &auth_key, &error)) {
    report("skid-sim", "invalid configuration: %s", error.c_str());
    return kExitConfig;
  }
  // The daemon's schedule (rescaled, ends retimed): the same one here.
  follow_reference(&traj, config.platform, config.ocp, config.trajectory);
  if (check_only) {
    std::printf("skid-sim: configuration OK\n");
    return 0;
  }
  const SimProcessParams& sp = config.simulator;
  SimOptions opt;
  opt.duration_s = duration_s < 0.0 ? sp.duration_s : duration_s;
  opt.pose_gap_at_s = pose_gap_at_s;
  opt.pose_gap_s = pose_gap_s;
  opt.log_rate_hz = log_rate_hz;

  // The CSV outputs: large buffers (rare writes from the loop), the header written here.
  const auto open_csv = [](const std::string& path, const char* flag, char* buf, std::size_t size,
                           const char* header, UniqueFile* f) {
    f->reset(std::fopen(path.c_str(), "w"));
    if (!*f) {
      report("skid-sim", "%s %s: cannot write: %s", flag, path.c_str(), std::strerror(errno));
      return false;
    }
    std::setvbuf(f->get(), buf, _IOFBF, size);
    std::fprintf(f->get(), "%s\n", header);
    return true;
  };
  UniqueFile log, commands;
  static char logbuf[1 << 20], commands_buf[1 << 20];
  if (!log_path.empty()) {
    if (!open_csv(log_path, "--log-csv", logbuf, sizeof logbuf,
                  "time_s,ref_time_s,ref_x,ref_y,ref_alpha,true_x,true_y,true_alpha,meas_x,meas_y,"
                  "meas_alpha,cmd_right,cmd_left,mode,braking,wheel_right,wheel_left,pos_err_m,"
                  "pos_err_measured_m,heading_err_rad,vel_err_mps,ref_time_clock_s,schedule_lag_s",
                  &log))
      return kExitCantCreate;
    opt.log_csv = log.get();
  }
  if (!commands_path.empty()) {
    if (!open_csv(commands_path, "--commands-csv", commands_buf, sizeof commands_buf, kCommandsCsvHeader,
                  &commands))
      return kExitCantCreate;
    opt.commands_csv = commands.get();
  }

  boost::asio::io_context io;
  UdpEndpoint sock(io);
  SimSockets sockets{&sock, {}, {}, auth_key};
  if (!sock.open(sp.bind_address, static_cast<uint16_t>(sp.command_port), sp.allowed_senders, &error) ||
      !UdpEndpoint::make_endpoint(sp.pose_address, static_cast<uint16_t>(sp.pose_port), &sockets.pose, &error) ||
      !UdpEndpoint::make_endpoint(sp.wheel_address, static_cast<uint16_t>(sp.wheel_port), &sockets.wheel, &error)) {
    report("skid-sim", "%s", error.c_str());
    return kExitOsErr;
  }

  install_stop_signals();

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
    report("skid-sim", "invalid configuration: %s", e.what());
    return kExitConfig;
  }

  // On the heap: the histogram and the statistics are large.
  const auto loop = std::make_unique<SimLoop>(config, *traj, plant.get(), sockets, opt);
  report("skid-sim", "commands on %s:%d, pose -> %s:%d, wheel speeds -> %s:%d, %s",
         sp.bind_address.c_str(), sp.command_port, sp.pose_address.c_str(), sp.pose_port,
         sp.wheel_address.c_str(), sp.wheel_port, traj->name().c_str());
  loop->run();
  log.reset();
  commands.reset();

  const SimStats& st = loop->stats();
  report("skid-sim",
         "%ld steps (%.1f s), commands %s, run %ld hold %ld stop %ld, braking %ld "
         "steps, position error rms %.4f m max %.4f m (ground truth against the commanded "
         "trajectory time; against the simulator's clock rms %.4f m), schedule lag max %.3f s "
         "final %.3f s",
         st.steps, plant->time_s(), st.cmd_counts.to_string().c_str(), st.mode_count[1],
         st.mode_count[2], st.mode_count[3], st.braking_cycles, st.pos_err.rms(), st.pos_err.max(),
         st.pos_err_clock.rms(), st.max_schedule_lag_s, st.final_schedule_lag_s);
  if (!summary_path.empty() && !write_json_file(summary_path, sim_summary(*loop, *plant, *traj), &error)) {
    report("skid-sim", "--summary-json %s", error.c_str());
    return kExitCantCreate;
  }
  return 0;
}
