// skid-sim: the simulated low-level controller (Beckhoff loop) and platform as a process.
// Receives WHEEL_COMMAND, runs skid::Plant in real time (absolute deadlines, plant.loop_rate_hz),
// sends WHEEL_SPEEDS at simulator.wheel_rate_hz and POSE as the plant's VSLAM delivers fixes
// (noise, latency, dropouts). Without a valid RUN command for simulator.command_timeout_s it
// brakes. Tracking is scored against the configured trajectory at the trajectory time each
// WHEEL_COMMAND carries (the reference the daemon was tracking), and also against the
// simulator's clock since the first RUN command; the difference is the schedule lag.
// This file is the start-up: flags, configuration, sockets, plant; the loop is
// programs/skid-sim/sim_loop.hpp,
// the summary programs/skid-sim/sim_summary.hpp.
#include <boost/asio/io_context.hpp>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app_config/auth_key.hpp"
#include "runtime/cli.hpp"
#include "runtime/daemon_io.hpp"
#include "runtime/log.hpp"
#include "runtime/rt.hpp"
#include "runtime/signals.hpp"
#include "skid-sim/sim_loop.hpp"
#include "skid-sim/sim_summary.hpp"
#include "skid/config.hpp"
#include "skid/reference.hpp"
#include "skid/plant.hpp"
#include "skid/se2.hpp"
#include "runtime/udp.hpp"
#include "skid_version.hpp"

namespace {
using namespace skid;

// A step's "the process goes on", as parse_flags() has it; any other value is the exit code.
constexpr int kGoOn = -1;

struct SimFlags {
  std::vector<std::string> config_files;
  double duration_s = -1.0;  // < 0: simulator.duration_s
  std::string summary_path, log_path, commands_path;
  double log_rate_hz = 100.0;
  bool check_only = false;
  double pose_gap_at_s = -1.0, pose_gap_s = 0.0;
};

// What the checks make and the run keeps.
struct SimStartup {
  AppConfig config;
  std::unique_ptr<Trajectory> traj;
  protocol::AuthKey auth_key;  // simulator.auth: a key file others can read is refused (78)
};

// The CSV outputs; closed (and flushed) after the run, before the summary.
struct CsvFiles {
  UniqueFile log, commands;
};

int parse_command_line(int argc, char** argv, SimFlags* f) {
  CLI::App app{"skid-sim: simulated low-level controller and platform over UDP"};
  skid::add_version_flag(app, "skid-sim");
  app.add_option("--config", f->config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  app.add_option("--duration-s", f->duration_s,
                 "run this long, then exit (0: until SIGTERM; default simulator.duration_s)")
      ->check(bounded(0.0, 1e7));
  app.add_option("--summary-json", f->summary_path, "tracking table and counters on exit");
  app.add_option("--log-csv", f->log_path, "CSV log of the run");
  app.add_option("--log-rate-hz", f->log_rate_hz, "CSV rows per second")
      ->check(bounded(0.01, 100000.0))
      ->capture_default_str();
  app.add_option("--commands-csv", f->commands_path,
                 "CSV of every accepted WHEEL_COMMAND as received (with the measured wheel speeds "
                 "it names and the true pose)");
  app.add_flag("--check-config", f->check_only,
               "validate the configuration and the outputs, then exit: 0, 78 or 73");
  app.add_option("--pose-gap-at-s", f->pose_gap_at_s,
                 "test: stop sending POSE at this time [s] (default: never)")
      ->check(bounded(0.0, 1e7));
  app.add_option("--pose-gap-s", f->pose_gap_s, "test: ... for this long [s] (VSLAM outage)")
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
  return parse_flags(app, "skid-sim", argc, argv);
}

// The configuration, the trajectory, the outputs and the key; --check-config ends after these.
int load_and_check(const SimFlags& f, SimStartup* s) {
  if (const int rc = load_config_or_report("skid-sim", f.config_files,
                                           default_config_path("skid-sim.yaml"), &s->config))
    return rc;
  if (const int rc = make_trajectory_or_report("skid-sim", s->config, &s->traj)) return rc;
  if (const int rc = check_outputs("skid-sim", {{"--log-csv", f.log_path}, {"--commands-csv", f.commands_path},
                                           {"--summary-json", f.summary_path}}))
    return rc;
  std::string error;
  if (!load_auth_key("simulator.auth.key_file", s->config.simulator.auth.key_file, &s->auth_key, &error)) {
    report("skid-sim", "invalid configuration: %s", error.c_str());
    return kExitConfig;
  }
  // The daemon's schedule (rescaled, ends retimed): the same one here.
  follow_reference(&s->traj, s->config.platform, s->config.ocp, s->config.trajectory);
  return kGoOn;
}

SimOptions sim_options(const SimFlags& f, const SimProcessParams& sp) {
  SimOptions opt;
  opt.duration_s = f.duration_s < 0.0 ? sp.duration_s : f.duration_s;
  opt.pose_gap_at_s = f.pose_gap_at_s;
  opt.pose_gap_s = f.pose_gap_s;
  opt.log_rate_hz = f.log_rate_hz;
  return opt;
}

// A CSV output with its header: a large buffer (the loop writes rarely), the header written here.
bool open_csv(const std::string& path, const char* flag, char* buf, std::size_t size,
              const char* header, UniqueFile* f) {
  f->reset(std::fopen(path.c_str(), "w"));
  if (!*f) {
    report("skid-sim", "%s %s: cannot write: %s", flag, path.c_str(), std::strerror(errno));
    return false;
  }
  std::setvbuf(f->get(), buf, _IOFBF, size);
  std::fprintf(f->get(), "%s\n", header);
  return true;
}

// --log-csv, then --commands-csv, each when given; false (reported) when one cannot be written.
bool open_csv_files(const SimFlags& f, CsvFiles* files, SimOptions* opt) {
  static char logbuf[1 << 20], commands_buf[1 << 20];
  if (!f.log_path.empty()) {
    if (!open_csv(f.log_path, "--log-csv", logbuf, sizeof logbuf,
                  "time_s,ref_time_s,ref_x,ref_y,ref_alpha,true_x,true_y,true_alpha,meas_x,meas_y,"
                  "meas_alpha,cmd_right,cmd_left,mode,braking,wheel_right,wheel_left,pos_err_m,"
                  "pos_err_measured_m,heading_err_rad,vel_err_mps,ref_time_clock_s,schedule_lag_s",
                  &files->log))
      return false;
    opt->log_csv = files->log.get();
  }
  if (!f.commands_path.empty()) {
    if (!open_csv(f.commands_path, "--commands-csv", commands_buf, sizeof commands_buf, kCommandsCsvHeader,
                  &files->commands))
      return false;
    opt->commands_csv = files->commands.get();
  }
  return true;
}

// The command socket (bound) and the POSE and WHEEL_SPEEDS destinations; false (reported)
// otherwise.
bool open_sockets(const SimProcessParams& sp, SimSockets* sockets) {
  std::string error;
  if (!sockets->sock->open(sp.bind_address, static_cast<uint16_t>(sp.command_port), sp.allowed_senders, &error) ||
      !UdpEndpoint::make_endpoint(sp.pose_address, static_cast<uint16_t>(sp.pose_port), &sockets->pose, &error) ||
      !UdpEndpoint::make_endpoint(sp.wheel_address, static_cast<uint16_t>(sp.wheel_port), &sockets->wheel, &error)) {
    report("skid-sim", "%s", error.c_str());
    return false;
  }
  return true;
}

// simulator.realtime, best effort: what could not be applied is reported and the run goes on.
void apply_realtime(const SimProcessParams& sp) {
  rt::RtSettings rs;
  rs.fifo_priority = sp.realtime.fifo_priority;
  rs.cpu = sp.realtime.cpu_affinity;
  rs.lock_memory = sp.realtime.lock_memory;
  const rt::RtResult rr = rt::apply_rt_settings(rs);
  if (!rr.messages.empty()) std::fprintf(stderr, "skid-sim: real-time settings degraded:\n%s", rr.messages.c_str());
}

// The plant at the trajectory's start moved by sim.initial_offset; kExitConfig (reported) when the
// plant rejects its parameters.
int make_plant(const AppConfig& config, const Trajectory& traj, std::unique_ptr<Plant>* plant) {
  const Pose start = se2_compose(traj.sample(0.0).pose, config.sim.initial_offset);
  try {
    *plant = std::make_unique<Plant>(config.plant, start);
  } catch (const std::exception& e) {
    report("skid-sim", "invalid configuration: %s", e.what());
    return kExitConfig;
  }
  return kGoOn;
}

void report_addresses(const SimProcessParams& sp, const Trajectory& traj) {
  report("skid-sim", "commands on %s:%d, pose -> %s:%d, wheel speeds -> %s:%d, %s",
         sp.bind_address.c_str(), sp.command_port, sp.pose_address.c_str(), sp.pose_port,
         sp.wheel_address.c_str(), sp.wheel_port, traj.name().c_str());
}

// The tracking line and the summary file: 0 or kExitCantCreate.
int report_run(const SimFlags& f, const SimLoop& loop, const Plant& plant, const Trajectory& traj) {
  const SimStats& st = loop.stats();
  report("skid-sim",
         "%ld steps (%.1f s), commands %s, run %ld hold %ld stop %ld, braking %ld "
         "steps, position error rms %.4f m max %.4f m (ground truth against the commanded "
         "trajectory time; against the simulator's clock rms %.4f m), schedule lag max %.3f s "
         "final %.3f s",
         st.steps, plant.time_s(), st.cmd_counts.to_string().c_str(), st.mode_count[1],
         st.mode_count[2], st.mode_count[3], st.braking_cycles, st.pos_err.rms(), st.pos_err.max(),
         st.pos_err_clock.rms(), st.max_schedule_lag_s, st.final_schedule_lag_s);
  std::string error;
  if (!f.summary_path.empty() && !write_json_file(f.summary_path, sim_summary(loop, plant, traj), &error)) {
    report("skid-sim", "--summary-json %s", error.c_str());
    return kExitCantCreate;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  SimFlags flags;
  if (const int rc = parse_command_line(argc, argv, &flags); rc != kGoOn) return rc;
  SimStartup s;
  if (const int rc = load_and_check(flags, &s); rc != kGoOn) return rc;
  if (flags.check_only) {
    std::printf("skid-sim: configuration OK\n");
    return 0;
  }
  const SimProcessParams& sp = s.config.simulator;
  SimOptions opt = sim_options(flags, sp);
  CsvFiles csv;
  if (!open_csv_files(flags, &csv, &opt)) return kExitCantCreate;
  boost::asio::io_context io;
  UdpEndpoint sock(io);
  SimSockets sockets{&sock, {}, {}, s.auth_key};
  if (!open_sockets(sp, &sockets)) return kExitOsErr;
  install_stop_signals();
  apply_realtime(sp);
  std::unique_ptr<Plant> plant;
  if (const int rc = make_plant(s.config, *s.traj, &plant); rc != kGoOn) return rc;
  // On the heap: the histogram and the statistics are large.
  const auto loop = std::make_unique<SimLoop>(s.config, *s.traj, plant.get(), sockets, opt);
  report_addresses(sp, *s.traj);
  loop->run();
  csv.log.reset();
  csv.commands.reset();
  return report_run(flags, *loop, *plant, *s.traj);
}
