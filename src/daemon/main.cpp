// skid-nmpcd: the NMPC daemon. Reads POSE and WHEEL_SPEEDS over UDP, runs the estimator and the
// controller in a periodic real-time loop and sends WHEEL_COMMAND every cycle (docs/daemon.md).
// This file is the start-up and shutdown: flags, configuration, sockets, then the loop on its
// own thread (control_loop.hpp), the status side on this one (status.hpp) and the summary
// (daemon_summary.hpp).
#include <boost/asio/io_context.hpp>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include "auth_key.hpp"
#include "cli.hpp"
#include "control_loop.hpp"
#include "core.hpp"
#include "mission.hpp"
#include "operator_link.hpp"
#include "operator_server.hpp"
#include "reload.hpp"
#include "daemon_io.hpp"
#include "daemon_summary.hpp"
#include "log.hpp"
#include "signals.hpp"
#include "skid/config.hpp"
#include "skid/feasibility.hpp"
#include "skid/names.hpp"
#include "skid/text_file.hpp"
#include "status.hpp"
#include "udp.hpp"
#include "skid_version.hpp"

int main(int argc, char** argv) {
  using namespace skid;
  CLI::App app{"skid-nmpcd: real-time NMPC for a skid-steered platform (UDP in, UDP out)"};
  skid::add_version_flag(app, "skid-nmpcd");
  std::vector<std::string> config_files;
  bool check_only = false;
  std::string summary_path;
  double duration_s = 0.0;
  app.add_option("--config", config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  bool check_bind = false;
  app.add_flag("--check-config", check_only,
               "run every start-up check (config, trajectory, solver with its options, addresses, "
               "log file and --summary-json writable) and exit: 0, 78 or 73");
  app.add_flag("--check-bind", check_bind,
               "with --check-config, also bind the input sockets (a port below 1024 for a "
               "non-root user fails)")
      ->needs("--check-config");
  bool print_config = false;
  app.add_flag("--print-config", print_config,
               "print the effective configuration (the built-in defaults with every --config "
               "applied) as YAML and exit: 0, 66 or 78");
  app.add_option("--summary-json", summary_path, "write the run summary here on exit");
  app.add_option("--duration-s", duration_s, "stop after this many seconds (0: until SIGTERM)")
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
  if (const int rc = parse_flags(app, "skid-nmpcd", argc, argv); rc >= 0) return rc;

  // From here on SIGTERM / SIGINT end the process through the STOP path (even during start-up).
  install_stop_signals();

  AppConfig config;
  std::string error;
  const std::string def = default_config_path("skid-nmpcd.yaml");
  if (const int rc = load_config_or_report("skid-nmpcd", config_files, def, &config)) return rc;
  if (print_config) {
    std::fputs(config_yaml_text(config_entries(config)).c_str(), stdout);
    return 0;
  }
  const SafetyParams safety = safety_params(config);
  if (!safety.IsValid(&error)) {
    report("skid-nmpcd", "invalid configuration: daemon.%s", error.c_str());
    return kExitConfig;
  }
  // Outputs before the run: a summary or log lost at the end of a long run is found too late.
  if (const int rc = check_outputs("skid-nmpcd", {{"daemon.status.log_file", config.daemon.status.log_file},
                                                  {"--summary-json", summary_path}}))
    return rc;
  std::unique_ptr<Trajectory> trajectory;
  if (const int rc = make_trajectory_or_report("skid-nmpcd", config, &trajectory)) return rc;
  ReferencePrep prep;  // rescale and creep replace *trajectory by the retimed one
  if (!prepare_reference(&trajectory, config.platform, config.ocp, config.trajectory, &prep,
                         &error)) {
    report("skid-nmpcd", "invalid configuration: %s", error.c_str());
    return kExitConfig;
  }
  const DaemonParams& d = config.daemon;
  // Everything start-up runs, in the same order, so --check-config fails where start-up would.
  // A solver that rejects its options (an unknown Ipopt option) is a configuration error: 78,
  // which systemd's RestartPreventExitStatus does not retry.
  // The start-up mission borrows the trajectory, which lives here to the end (the async
  // solver's controller tracks it too).
  std::unique_ptr<Mission> startup =
      make_mission(trajectory->name(), *trajectory, config.platform, config.ocp, config.solver, &error);
  if (!startup) {
    report("skid-nmpcd", "invalid configuration: controller could not be made: %s",
           error.c_str());
    return kExitConfig;
  }
  startup->prep = prep;
  const WheelFloor& startup_floor = startup->controller->wheel_floor();
  DaemonCore core(config.platform, config.ocp, config.solver, config.estimator, safety,
                  std::move(startup));
  core.set_autostart(config.mission.autostart);
  // solver.threading: async: the solver side's own controller, made (and its options checked)
  // here like the core's (docs/daemon.md, "Solver threading").
  std::unique_ptr<AsyncSolver> async;
  if (config.solver.threading == SolverThreading::kAsync) {
    async = make_async_solver(config.platform, config.ocp, config.solver, *trajectory,
                              d.histogram_max_us, &error);
    if (!async) {
      report("skid-nmpcd", "invalid configuration: controller could not be made: %s",
             error.c_str());
      return kExitConfig;
    }
    core.set_async_planner(&async->command);
  }
  if (!resolve_addresses(d, &error)) {
    report("skid-nmpcd", "invalid configuration: %s", error.c_str());
    return kExitConfig;
  }
  protocol::AuthKey auth_key;  // daemon.auth: a key file others can read is refused (78)
  if (!load_auth_key("daemon.auth.key_file", d.auth.key_file, &auth_key, &error)) {
    report("skid-nmpcd", "invalid configuration: %s", error.c_str());
    return kExitConfig;
  }
  if (check_bind && !check_binds(d, &error)) {
    report("skid-nmpcd", "invalid configuration: %s", error.c_str());
    return kExitConfig;
  }
  if (check_only) {
    std::printf("skid-nmpcd: configuration OK (%s)\n",
                printable_text(config_files.empty() ? def : config_files.back()).c_str());
    return 0;
  }
  Log log("skid-nmpcd", parse_log_level(d.status.log_level), d.status.log_file);
  if (!log.ok()) {
    report("skid-nmpcd", "daemon.status.log_file %s", log.error().c_str());
    return kExitCantCreate;
  }
  const char* backend = enum_name(config.solver.backend);
  const char* threading = enum_name(config.solver.threading);

  boost::asio::io_context io;
  UdpEndpoint pose_sock(io), wheel_sock(io);
  LoopSockets sockets{&pose_sock, &wheel_sock, {}};
  if (!pose_sock.open(d.bind_address, static_cast<uint16_t>(d.pose_port), d.allowed_senders, &error,
                      d.receive_buffer_bytes) ||
      !wheel_sock.open(d.bind_address, static_cast<uint16_t>(d.wheel_port), d.allowed_senders,
                       &error, d.receive_buffer_bytes) ||
      !UdpEndpoint::make_endpoint(d.command_address, static_cast<uint16_t>(d.command_port),
                                  &sockets.command, &error)) {
    log(LogLevel::kError, "%s", error.c_str());
    return kExitOsErr;
  }
  log(LogLevel::kInfo,
      "listening on %s (pose %d, wheel speeds %d), commands to %s:%d, %.0f Hz, solver %s (%s), "
      "trajectory %s (%.1f s)",
      d.bind_address.c_str(), d.pose_port, d.wheel_port, d.command_address.c_str(), d.command_port,
      d.control_rate_hz, backend, threading, trajectory->name().c_str(), trajectory->duration_s());
  if (async) {
    const AsyncSolverOptions& a = config.solver.async;
    log(LogLevel::kInfo,
        "solver thread (solver.threading: async): SCHED_FIFO %d (0 = normal), cpu %d (-1: the "
        "CPU after the loop's when it is pinned), max plan age %.3f s, delay compensation q%.2f "
        "of the measured delays up to %.3f s",
        a.fifo_priority, a.cpu_affinity, a.max_plan_age_s, a.delay_quantile, a.max_delay_s);
  }
  // Before the loop starts (it never logs): where the reference leaves the wheel bounds.
  if (prep.ramp.ramped() || prep.rescale.rescaled() || prep.creep.retimed() ||
      !prep.feasibility.feasible()) {
    log(prep.rescale.rescaled() || !prep.feasibility.feasible() ? LogLevel::kWarn : LogLevel::kInfo,
        "trajectory %s (trajectory.feasibility: %s, rest_ends: %s), %.1f s:",
        trajectory->name().c_str(), enum_name(config.trajectory.feasibility),
        enum_name(config.trajectory.rest_ends), trajectory->duration_s());
    std::istringstream lines(reference_prep_text(prep, "  "));
    for (std::string line; std::getline(lines, line);) log(LogLevel::kInfo, "%s", line.c_str());
  }
  // Forward only: where u_min gives way so the platform follows the reference to rest.
  {
    const WheelFloor& floor = startup_floor;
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
  log(LogLevel::kInfo, "datagram authentication %s", auth_key.enabled()
      ? ("on (HMAC-SHA256, key " + d.auth.key_file + "): unsigned datagrams are rejected").c_str()
      : "off");
  log(LogLevel::kInfo, "receive buffers: pose %d bytes, wheel speeds %d bytes (asked %d, 0 = default)",
      pose_sock.receive_buffer_granted(), wheel_sock.receive_buffer_granted(), d.receive_buffer_bytes);

  if (!config.mission.autostart)
    log(LogLevel::kInfo, "mission %s loaded; HOLD until an operator's Start (mission.autostart: false)",
        trajectory->name().c_str());
  PacketIntake intake(d, &core, auth_key);
  // On the heap: the event queue, the histograms and the snapshots are too large for the stack.
  const auto link = std::make_unique<OperatorLink>();
  const auto loop = std::make_unique<ControlLoop>(d, &core, &intake, sockets, link.get(),
                                                  async.get());
  // The status side and the operator interface's threads (started from here) off the loop's
  // CPU when it is pinned (docs/deployment.md, "Real time"); the loop and the solver thread pin
  // themselves.
  if (!rt::avoid_cpu(d.realtime.cpu_affinity))
    log(LogLevel::kWarn, "could not keep the interface threads off cpu %d", d.realtime.cpu_affinity);
  // The operator interface (docs/operator.md) on its own threads; under solver.threading: async
  // the solver thread tracks the start-up trajectory, so new missions are refused there.
  OperatorServer server(
      config, link.get(), [&log](LogLevel level, const std::string& line) { log(level, "%s", line.c_str()); },
      /*missions_allowed=*/!async, daemon_mission_factory(config));
  if (!server.start(&error)) {
    log(LogLevel::kError, "operator interface: %s", error.c_str());
    return kExitOsErr;
  }
  std::thread loop_thread([&]() { loop->run(duration_s); });
  // SIGHUP from here on: reload (docs/daemon.md, "Reload"), handled on the status side.
  install_reload_signal();
  const auto reload = [&]() {
    AppConfig next;
    std::string e;
    if (load_config(config_files, def, &next, &e) != 0) {
      log(LogLevel::kError, "reload: %s; nothing applied", e.c_str());
      return;
    }
    const ReloadPlan plan = plan_reload(config, next);
    for (const std::string& line : plan.applied) log(LogLevel::kInfo, "reload: %s (applied)", line.c_str());
    for (const std::string& line : plan.refused)
      log(LogLevel::kWarn, "reload: %s needs a restart (not applied)", line.c_str());
    if (plan.applied.empty() && plan.refused.empty()) log(LogLevel::kInfo, "reload: no change");
    apply_reload(next, &config);
    log.set_level(parse_log_level(config.daemon.status.log_level));
  };
  run_status(*loop, d.status, log, reload);
  loop_thread.join();
  server.stop();  // after the loop: every mission it let go is freed here

  DaemonSummary s = make_summary(*loop, core, intake, sockets);
  s.solver_backend = backend;
  s.solver_threading = threading;
  s.trajectory = trajectory->name();
  s.trajectory_duration_s = trajectory->duration_s();
  s.control_rate_hz = d.control_rate_hz;
  log(LogLevel::kInfo,
      "stopped (%s): %ld cycles, %ld overruns, cycle median %.0f us p99 %.0f us max %.0f us, "
      "pose %s, wheel speeds %s, %ld send errors%s, %ld stalls (longest %.3f s), kernel drops "
      "pose %ld wheel speeds %ld",
      s.exit_reason.c_str(), s.cycles, s.overruns, s.cycle_time_us.median, s.cycle_time_us.p99,
      s.cycle_time_us.max, s.pose_packets.to_string().c_str(), s.wheel_packets.to_string().c_str(),
      s.send_errors, s.send_fault ? " (send fault)" : "", s.stalls, s.stall_max_s,
      s.pose_kernel_dropped, s.wheel_kernel_dropped);
  if (!summary_path.empty() && !write_json_file(summary_path, to_json(s), &error)) {
    log(LogLevel::kError, "--summary-json %s", error.c_str());
    return kExitCantCreate;
  }
  return 0;
}
