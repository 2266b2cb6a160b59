// skid-nmpcd: the NMPC daemon. Reads POSE and WHEEL_SPEEDS over UDP, runs the estimator and the
// controller in a periodic real-time loop and sends WHEEL_COMMAND every cycle (docs/daemon.md).
// This file is the start-up and shutdown: flags, configuration, sockets, then the loop on its
// own thread (control_loop.hpp), the status side on this one (status.hpp) and the summary
// (daemon_summary.hpp).
#include <boost/asio/io_context.hpp>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app_config/auth_key.hpp"
#include "runtime/cli.hpp"
#include "skid-nmpcd/control_loop.hpp"
#include "daemon_core/core.hpp"
#include "daemon_core/mission.hpp"
#include "skid-nmpcd/operator_link.hpp"
#include "skid-nmpcd/operator/daemon_mission_factory.hpp"
#include "skid-nmpcd/operator/operator_server.hpp"
#include "skid-nmpcd/reload.hpp"
#include "runtime/daemon_io.hpp"
#include "skid-nmpcd/daemon_summary.hpp"
#include "runtime/log.hpp"
#include "runtime/signals.hpp"
#include "skid/config.hpp"
#include "skid/reference.hpp"
#include "skid/names.hpp"
#include "skid/text_file.hpp"
#include "skid-nmpcd/status.hpp"
#include "runtime/udp.hpp"
#include "skid_version.hpp"

namespace {
using namespace skid;

// A step's "the process goes on", as parse_flags() has it; any other value is the exit code.
constexpr int kGoOn = -1;

struct DaemonFlags {
  std::vector<std::string> config_files;
  bool check_only = false;
  bool check_bind = false;
  bool print_config = false;
  std::string summary_path;
  double duration_s = 0.0;
};

// What the checks make and the run keeps, in the order start-up makes it; the members are
// destroyed in the reverse order, so the trajectory outlives the core and the solver side that
// track it.
struct Startup {
  AppConfig config;
  std::string default_config;  // read when no --config is given
  SafetyParams safety;
  std::unique_ptr<Trajectory> trajectory;
  ReferencePrep prep;  // rescale and creep replace *trajectory by the retimed one
  const WheelFloor* startup_floor = nullptr;  // the start-up mission's, logged before the loop
  std::optional<DaemonCore> core;
  std::unique_ptr<AsyncSolver> async;
  protocol::AuthKey auth_key;  // daemon.auth: a key file others can read is refused (78)
};

// The run's parts, in the order set_up() makes them; the members are destroyed in the reverse
// order, the operator interface first and the log last.
struct Runtime {
  std::optional<Log> log;
  const char* backend = nullptr;
  const char* threading = nullptr;
  std::optional<boost::asio::io_context> io;
  std::optional<UdpEndpoint> pose_sock, wheel_sock;
  LoopSockets sockets;
  std::optional<PacketIntake> intake;
  std::unique_ptr<OperatorLink> link;
  std::unique_ptr<ControlLoop> loop;
  std::optional<OperatorServer> server;
};

int parse_command_line(int argc, char** argv, DaemonFlags* f) {
  CLI::App app{"skid-nmpcd: real-time NMPC for a skid-steered platform (UDP in, UDP out)"};
  skid::add_version_flag(app, "skid-nmpcd");
  app.add_option("--config", f->config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  app.add_flag("--check-config", f->check_only,
               "run every start-up check (config, trajectory, solver with its options, addresses, "
               "log file and --summary-json writable) and exit: 0, 78 or 73");
  app.add_flag("--check-bind", f->check_bind,
               "with --check-config, also bind the input sockets (a port below 1024 for a "
               "non-root user fails)")
      ->needs("--check-config");
  app.add_flag("--print-config", f->print_config,
               "print the effective configuration (the built-in defaults with every --config "
               "applied) as YAML and exit: 0, 66 or 78");
  app.add_option("--summary-json", f->summary_path, "write the run summary here on exit");
  app.add_option("--duration-s", f->duration_s, "stop after this many seconds (0: until SIGTERM)")
      ->check(bounded(0.0, 1e7))
      ->capture_default_str();
  app.footer(help_footer(
      {{0, "success (after SIGTERM / SIGINT or --duration-s; --check-config: all checks passed)"},
       {kExitUsage, "usage: unknown flag, missing value, number not finite or out of range"},
       {kExitNoInput, "a --config file (or the default) is missing, a directory or unreadable"},
       {kExitOsErr, "the sockets cannot be opened"},
       {kExitCantCreate, "daemon.status.log_file or --summary-json cannot be written"},
       {kExitConfig, "invalid configuration (the message names the key); systemd does not restart"}},
      "without --config: " + std::string(kSystemConfigDir) +
          "/skid-nmpcd.yaml (run from the build tree: <source>/config/skid-nmpcd.yaml); each "
          "--config is applied in order over the built-in defaults, which config/skid-nmpcd.yaml "
          "lists with their comments"));
  return parse_flags(app, "skid-nmpcd", argc, argv);
}

int config_error(const std::string& error) {
  report("skid-nmpcd", "invalid configuration: %s", error.c_str());
  return kExitConfig;
}

// The configuration files over the defaults (--print-config ends here), the safety parameters
// and the outputs.
int load_config_and_outputs(const DaemonFlags& f, Startup* s) {
  s->default_config = default_config_path("skid-nmpcd.yaml");
  if (const int rc = load_config_or_report("skid-nmpcd", f.config_files, s->default_config, &s->config))
    return rc;
  if (f.print_config) {
    std::fputs(config_yaml_text(config_entries(s->config)).c_str(), stdout);
    return 0;
  }
  std::string error;
  s->safety = safety_params(s->config);
  if (!s->safety.IsValid(&error)) {
    report("skid-nmpcd", "invalid configuration: daemon.%s", error.c_str());
    return kExitConfig;
  }
  // Outputs before the run: a summary or log lost at the end of a long run is found too late.
  if (const int rc = check_outputs("skid-nmpcd", {{"daemon.status.log_file", s->config.daemon.status.log_file},
                                                  {"--summary-json", f.summary_path}}))
    return rc;
  return kGoOn;
}

// The trajectory, retimed where the configuration asks (trajectory.feasibility, rest_ends).
int make_reference(Startup* s) {
  if (const int rc = make_trajectory_or_report("skid-nmpcd", s->config, &s->trajectory)) return rc;
  std::string error;
  if (!prepare_reference(&s->trajectory, s->config.platform, s->config.ocp, s->config.trajectory,
                         &s->prep, &error))
    return config_error(error);
  return kGoOn;
}

// The core with the start-up mission and, under solver.threading: async, the solver side.
// A solver that rejects its options (an unknown Ipopt option) is a configuration error: 78,
// which systemd's RestartPreventExitStatus does not retry.
int make_controllers(Startup* s) {
  const AppConfig& config = s->config;
  std::string error;
  // The start-up mission borrows the trajectory, which lives to the end (the async solver's
  // controller tracks it too).
  std::unique_ptr<Mission> startup = make_mission(s->trajectory->name(), *s->trajectory, config.platform,
                                                  config.ocp, config.solver, &error);
  if (!startup) return config_error("controller could not be made: " + error);
  startup->prep = s->prep;
  s->startup_floor = &startup->controller->wheel_floor();
  s->core.emplace(config.platform, config.ocp, config.solver, config.estimator, s->safety,
                  std::move(startup));
  s->core->set_autostart(config.mission.autostart);
  // solver.threading: async: the solver side's own controller, made (and its options checked)
  // here like the core's (docs/daemon.md, "Solver threading").
  if (config.solver.threading == SolverThreading::kAsync) {
    s->async = make_async_solver(config.platform, config.ocp, config.solver, *s->trajectory,
                                 config.daemon.histogram_max_us, &error);
    if (!s->async) return config_error("controller could not be made: " + error);
    s->core->set_async_planner(&s->async->command);
  }
  return kGoOn;
}

// The addresses, the key file and, with --check-bind, the input sockets.
int check_network(const DaemonFlags& f, Startup* s) {
  const DaemonParams& d = s->config.daemon;
  std::string error;
  if (!resolve_addresses(d, &error)) return config_error(error);
  if (!load_auth_key("daemon.auth.key_file", d.auth.key_file, &s->auth_key, &error))
    return config_error(error);
  if (f.check_bind && !check_binds(d, &error)) return config_error(error);
  return kGoOn;
}

// Everything start-up runs before the sockets, in the same order, so --check-config fails where
// start-up would.
int load_and_check(const DaemonFlags& f, Startup* s) {
  if (const int rc = load_config_and_outputs(f, s); rc != kGoOn) return rc;
  if (const int rc = make_reference(s); rc != kGoOn) return rc;
  if (const int rc = make_controllers(s); rc != kGoOn) return rc;
  return check_network(f, s);
}

int report_config_ok(const DaemonFlags& f, const Startup& s) {
  std::printf("skid-nmpcd: configuration OK (%s)\n",
              printable_text(f.config_files.empty() ? s.default_config : f.config_files.back()).c_str());
  return 0;
}

bool open_sockets(const DaemonParams& d, Runtime* r) {
  r->io.emplace();
  r->pose_sock.emplace(*r->io);
  r->wheel_sock.emplace(*r->io);
  r->sockets = LoopSockets{&*r->pose_sock, &*r->wheel_sock, {}};
  std::string error;
  if (!r->pose_sock->open(d.bind_address, static_cast<uint16_t>(d.pose_port), d.allowed_senders, &error,
                          d.receive_buffer_bytes) ||
      !r->wheel_sock->open(d.bind_address, static_cast<uint16_t>(d.wheel_port), d.allowed_senders,
                           &error, d.receive_buffer_bytes) ||
      !UdpEndpoint::make_endpoint(d.command_address, static_cast<uint16_t>(d.command_port),
                                  &r->sockets.command, &error)) {
    (*r->log)(LogLevel::kError, "%s", error.c_str());
    return false;
  }
  return true;
}

void log_addresses_and_solver(const Startup& s, const Runtime& r, Log& log) {
  const DaemonParams& d = s.config.daemon;
  log(LogLevel::kInfo,
      "listening on %s (pose %d, wheel speeds %d), commands to %s:%d, %.0f Hz, solver %s (%s), "
      "trajectory %s (%.1f s)",
      d.bind_address.c_str(), d.pose_port, d.wheel_port, d.command_address.c_str(), d.command_port,
      d.control_rate_hz, r.backend, r.threading, s.trajectory->name().c_str(), s.trajectory->duration_s());
  if (s.async) {
    const AsyncSolverOptions& a = s.config.solver.async;
    log(LogLevel::kInfo,
        "solver thread (solver.threading: async): SCHED_FIFO %d (0 = normal), cpu %d (-1: the "
        "CPU after the loop's when it is pinned), max plan age %.3f s, delay compensation q%.2f "
        "of the measured delays up to %.3f s",
        a.fifo_priority, a.cpu_affinity, a.max_plan_age_s, a.delay_quantile, a.max_delay_s);
  }
}

// Before the loop starts (it never logs): where the reference leaves the wheel bounds.
void log_reference_prep(const Startup& s, Log& log) {
  const ReferencePrep& prep = s.prep;
  if (!(prep.ramp.ramped() || prep.rescale.rescaled() || prep.creep.retimed() ||
        !prep.feasibility.feasible()))
    return;
  log(prep.rescale.rescaled() || !prep.feasibility.feasible() ? LogLevel::kWarn : LogLevel::kInfo,
      "trajectory %s (trajectory.feasibility: %s, rest_ends: %s), %.1f s:",
      s.trajectory->name().c_str(), enum_name(s.config.trajectory.feasibility),
      enum_name(s.config.trajectory.rest_ends), s.trajectory->duration_s());
  std::istringstream lines(reference_prep_text(prep, "  "));
  for (std::string line; std::getline(lines, line);) log(LogLevel::kInfo, "%s", line.c_str());
}

// Forward only: where u_min gives way so the platform follows the reference to rest.
void log_wheel_floor(const WheelFloor& floor, Log& log) {
  for (const WheelFloor::Rest& r : floor.rests()) {
    const double end = floor.release_end_s(r);
    char until[32] = "the end";
    if (std::isfinite(end)) std::snprintf(until, sizeof until, "%.2f s", end);
    log(LogLevel::kInfo,
        "wheel floor: u_min released for a stop at rest, trajectory time %.2f s to %s "
        "(the reference at rest from %.2f s; docs/velocity.md)",
        floor.release_begin_s(r), until, r.begin_s);
  }
}

void log_intake_and_mission(const Startup& s, const Runtime& r, Log& log) {
  const DaemonParams& d = s.config.daemon;
  log(LogLevel::kInfo, "datagram authentication %s", s.auth_key.enabled()
      ? ("on (HMAC-SHA256, key " + d.auth.key_file + "): unsigned datagrams are rejected").c_str()
      : "off");
  log(LogLevel::kInfo, "receive buffers: pose %d bytes, wheel speeds %d bytes (asked %d, 0 = default)",
      r.pose_sock->receive_buffer_granted(), r.wheel_sock->receive_buffer_granted(), d.receive_buffer_bytes);
  if (!s.config.mission.autostart)
    log(LogLevel::kInfo, "mission %s loaded; HOLD until an operator's Start (mission.autostart: false)",
        s.trajectory->name().c_str());
}

// The loop and the operator interface; the interface's threads run from here on.
int start_loop_and_operator(Startup* s, Runtime* r) {
  const DaemonParams& d = s->config.daemon;
  Log& log = *r->log;
  r->intake.emplace(d, &*s->core, s->auth_key);
  // On the heap: the event queue, the histograms and the snapshots are too large for the stack.
  r->link = std::make_unique<OperatorLink>();
  r->loop = std::make_unique<ControlLoop>(d, &*s->core, &*r->intake, r->sockets, r->link.get(),
                                          s->async.get());
  // The status side and the operator interface's threads (started from here) off the loop's
  // CPU when it is pinned (docs/deployment.md, "Real time"); the loop and the solver thread pin
  // themselves.
  if (!rt::avoid_cpu(d.realtime.cpu_affinity))
    log(LogLevel::kWarn, "could not keep the interface threads off cpu %d", d.realtime.cpu_affinity);
  // The operator interface (docs/operator.md) on its own threads; under solver.threading: async
  // the solver thread tracks the start-up trajectory, so new missions are refused there.
  r->server.emplace(
      s->config, r->link.get(), [&log](LogLevel level, const std::string& line) { log(level, "%s", line.c_str()); },
      /*missions_allowed=*/!s->async, daemon_mission_factory(s->config));
  std::string error;
  if (!r->server->start(&error)) {
    log(LogLevel::kError, "operator interface: %s", error.c_str());
    return kExitOsErr;
  }
  return kGoOn;
}

// The log, the sockets, the start-up lines, the loop and the operator interface.
int set_up(Startup* s, Runtime* r) {
  const DaemonParams& d = s->config.daemon;
  r->log.emplace("skid-nmpcd", parse_log_level(d.status.log_level), d.status.log_file);
  if (!r->log->ok()) {
    report("skid-nmpcd", "daemon.status.log_file %s", r->log->error().c_str());
    return kExitCantCreate;
  }
  r->backend = enum_name(s->config.solver.backend);
  r->threading = enum_name(s->config.solver.threading);
  if (!open_sockets(d, r)) return kExitOsErr;
  log_addresses_and_solver(*s, *r, *r->log);
  log_reference_prep(*s, *r->log);
  log_wheel_floor(*s->startup_floor, *r->log);
  log_intake_and_mission(*s, *r, *r->log);
  return start_loop_and_operator(s, r);
}

// SIGHUP: the files read again and applied where that needs no restart (docs/daemon.md, "Reload").
void reload(const DaemonFlags& f, Startup* s, Log& log) {
  AppConfig next;
  std::string e;
  if (load_config(f.config_files, s->default_config, &next, &e) != 0) {
    log(LogLevel::kError, "reload: %s; nothing applied", e.c_str());
    return;
  }
  const ReloadPlan plan = plan_reload(s->config, next);
  for (const std::string& line : plan.applied) log(LogLevel::kInfo, "reload: %s (applied)", line.c_str());
  for (const std::string& line : plan.refused)
    log(LogLevel::kWarn, "reload: %s needs a restart (not applied)", line.c_str());
  if (plan.applied.empty() && plan.refused.empty()) log(LogLevel::kInfo, "reload: no change");
  apply_reload(next, &s->config);
  log.set_level(parse_log_level(s->config.daemon.status.log_level));
}

// The loop on its own thread, the status side on this one, until the loop ends.
void run(const DaemonFlags& f, Startup* s, Runtime* r) {
  ControlLoop& loop = *r->loop;
  std::thread loop_thread([&]() { loop.run(f.duration_s); });
  // SIGHUP from here on: reload (docs/daemon.md, "Reload"), handled on the status side.
  install_reload_signal();
  run_status(loop, s->config.daemon.status, *r->log, [&]() { reload(f, s, *r->log); },
             /*ready_at_start=*/!s->config.mission.autostart);
  loop_thread.join();
  r->server->stop();  // after the loop: every mission it let go is freed here
}

// The stop line and the summary file: 0 or kExitCantCreate.
int report_summary(const DaemonFlags& f, const Startup& s, Runtime* r) {
  Log& log = *r->log;
  DaemonSummary sm = make_summary(*r->loop, *s.core, *r->intake, r->sockets);
  sm.solver_backend = r->backend;
  sm.solver_threading = r->threading;
  sm.trajectory = s.trajectory->name();
  sm.trajectory_duration_s = s.trajectory->duration_s();
  sm.control_rate_hz = s.config.daemon.control_rate_hz;
  log(LogLevel::kInfo,
      "stopped (%s): %ld cycles, %ld overruns, cycle median %.0f us p99 %.0f us max %.0f us, "
      "pose %s, wheel speeds %s, %ld send errors%s, %ld stalls (longest %.3f s), kernel drops "
      "pose %ld wheel speeds %ld",
      sm.exit_reason.c_str(), sm.cycles, sm.overruns, sm.cycle_time_us.median, sm.cycle_time_us.p99,
      sm.cycle_time_us.max, sm.pose_packets.to_string().c_str(), sm.wheel_packets.to_string().c_str(),
      sm.send_errors, sm.send_fault ? " (send fault)" : "", sm.stalls, sm.stall_max_s,
      sm.pose_kernel_dropped, sm.wheel_kernel_dropped);
  std::string error;
  if (!f.summary_path.empty() && !write_json_file(f.summary_path, to_json(sm), &error)) {
    log(LogLevel::kError, "--summary-json %s", error.c_str());
    return kExitCantCreate;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  DaemonFlags flags;
  if (const int rc = parse_command_line(argc, argv, &flags); rc != kGoOn) return rc;
  // From here on SIGTERM / SIGINT end the process through the STOP path (even during start-up).
  install_stop_signals();
  Startup start;
  if (const int rc = load_and_check(flags, &start); rc != kGoOn) return rc;
  if (flags.check_only) return report_config_ok(flags, start);
  Runtime runtime;
  if (const int rc = set_up(&start, &runtime); rc != kGoOn) return rc;
  run(flags, &start, &runtime);
  return report_summary(flags, start, &runtime);
}
