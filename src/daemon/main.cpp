// skid-nmpcd: the NMPC daemon. Reads POSE and WHEEL_SPEEDS over UDP, runs the estimator and the
// controller in a periodic real-time loop and sends WHEEL_COMMAND every cycle (DESIGN section 3).
// Slow work (logging, status, systemd notification) runs on a second thread fed by a lock-free
// queue; the loop never waits on it.
#include <systemd/sd-daemon.h>

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <thread>

#include "cli.hpp"
#include "core.hpp"
#include "daemon_io.hpp"
#include "rt.hpp"
#include "skid/config.hpp"
#include "skid/metrics.hpp"
#include "skid/protocol.hpp"
#include "spsc_queue.hpp"
#include "udp.hpp"
#include "skid_version.hpp"

namespace {

using namespace skid;

std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal.store(sig); }

enum class EventKind { kModeChange, kStatus, kInitSolve };
// Plain data only: pushed by the real-time loop, so no strings.
struct Event {
  EventKind kind = EventKind::kStatus;
  double time_s = 0.0;
  State from = State::kWaitData, to = State::kWaitData;
  const char* reason = "";
  long cycles = 0, overruns = 0, fallbacks = 0;
  uint64_t pose_rejected = 0, wheel_rejected = 0;
  long foreign = 0;
  double cycle_p99_us = 0.0, solve_us = 0.0;
  int iterations = 0;
  bool usable = false;
  double traj_t_s = 0.0;
};

enum class Level { kTrace, kDebug, kInfo, kWarn, kError, kOff };
Level parse_level(const std::string& s) {
  if (s == "trace") return Level::kTrace;
  if (s == "debug") return Level::kDebug;
  if (s == "warn") return Level::kWarn;
  if (s == "error") return Level::kError;
  if (s == "off") return Level::kOff;
  return Level::kInfo;
}

class Log {
 public:
  Log(const StatusParams& p) : level_(parse_level(p.log_level)) {
    if (!p.log_file.empty()) file_ = std::fopen(p.log_file.c_str(), "a");
    if (!file_) file_ = stderr;
  }
  ~Log() {
    if (file_ != stderr) std::fclose(file_);
  }
  template <typename... A>
  void operator()(Level l, const char* fmt, A... a) {
    if (l < level_) return;
    static const char* names[] = {"trace", "debug", "info", "warn", "error", "off"};
    std::fprintf(file_, "skid-nmpcd [%s] ", names[static_cast<int>(l)]);
    std::fprintf(file_, fmt, a...);
    std::fputc('\n', file_);
    std::fflush(file_);
  }

 private:
  Level level_;
  std::FILE* file_ = nullptr;
};

struct LoopStats {
  explicit LoopStats(int max_us)
      : cycle(max_us), receive(max_us), logic(max_us), solve(max_us), send(max_us),
        outside_solver(max_us), wake_latency(max_us) {}
  LatencyHistogram cycle, receive, logic, solve, send, outside_solver, wake_latency;
  long cycles = 0;           // timed cycles (start-up solves excluded)
  long init_cycles = 0;
  double init_solve_us_max = 0.0;
  long commands_sent = 0, send_errors = 0;
  long cycles_over_1ms = 0;
  bool stop_sent = false;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skid-nmpcd: real-time NMPC for a skid-steered platform (UDP in, UDP out)"};
  skid::add_version_flag(app, "skid-nmpcd");
  std::vector<std::string> config_files;
  bool check_only = false;
  std::string summary_path;
  double duration_s = 0.0;
  app.add_option("--config", config_files,
                 "YAML config (repeatable: applied in order over the defaults; default "
                 "config/skid-nmpcd.yaml)");
  app.add_flag("--check-config", check_only, "validate the configuration and exit (0 or 78)");
  app.add_option("--summary-json", summary_path, "write the run summary here on exit");
  app.add_option("--duration-s", duration_s, "stop after this many seconds (0: until SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  if (const int rc = parse_flags(app, argc, argv); rc >= 0) return rc;

  // From here on SIGTERM / SIGINT end the process through the STOP path (even during start-up).
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);

  SkidConfig config;
  std::string error;
  const std::string def = default_config_path("skid-nmpcd.yaml");
  if (const int rc = load_config_or_report("skid-nmpcd", config_files, def, &config)) return rc;
  const SafetyParams safety = safety_params(config);
  if (!safety.IsValid(&error)) {
    std::fprintf(stderr, "skid-nmpcd: invalid configuration: daemon.%s\n", error.c_str());
    return kExitConfig;
  }
  std::unique_ptr<Trajectory> trajectory;
  if (const int rc = make_trajectory_or_report("skid-nmpcd", config, &trajectory)) return rc;
  if (check_only) {
    std::printf("skid-nmpcd: configuration OK (%s)\n",
                config_files.empty() ? (def.empty() ? "built-in defaults" : def.c_str())
                                     : config_files.back().c_str());
    return 0;
  }
  const DaemonParams& d = config.daemon;
  Log log(d.status);

  DaemonCore core(config.platform, config.ocp, config.solver, config.estimator, safety,
                  *trajectory);
  if (!core.ok(&error)) {
    log(Level::kError, "controller could not be made: %s", error.c_str());
    return kExitSoftware;
  }

  boost::asio::io_context io;
  UdpEndpoint pose_sock(io), wheel_sock(io);
  boost::asio::ip::udp::endpoint command_ep;
  if (!pose_sock.open(d.bind_address, static_cast<uint16_t>(d.pose_port), d.allowed_senders, &error) ||
      !wheel_sock.open(d.bind_address, static_cast<uint16_t>(d.wheel_port), d.allowed_senders, &error) ||
      !UdpEndpoint::make_endpoint(d.command_address, static_cast<uint16_t>(d.command_port),
                                  &command_ep, &error)) {
    log(Level::kError, "%s", error.c_str());
    return kExitOsErr;
  }
  log(Level::kInfo,
      "listening on %s (pose %d, wheel speeds %d), commands to %s:%d, %.0f Hz, solver %s, "
      "trajectory %s (%.1f s)",
      d.bind_address.c_str(), d.pose_port, d.wheel_port, d.command_address.c_str(), d.command_port,
      d.control_rate_hz, config.solver.backend == SolverBackend::kRti ? "rti" : "ipopt",
      trajectory->name().c_str(), trajectory->duration_s());

  PacketIntake intake(d, &core);
  LoopStats stats(d.histogram_max_us);
  auto* queue = new SpscQueue<Event, 1024>();  // heap: too large for the stack
  std::atomic<bool> loop_done{false};
  std::atomic<long> heartbeat{0};
  const int64_t t_start_ns = rt::now_ns();
  auto daemon_s = [&](int64_t ns) { return rt::ns_to_s(ns - t_start_ns); };
  rt::PeriodicTimer timer(static_cast<int64_t>(1e9 / d.control_rate_hz + 0.5));
  std::string rt_messages;
  std::atomic<bool> rt_applied{false};

  std::thread loop([&]() {
    rt::RtSettings rs;
    rs.fifo_priority = d.realtime.fifo_priority;
    rs.cpu = d.realtime.cpu_affinity;
    rs.lock_memory = d.realtime.lock_memory;
    rt_messages = rt::apply_rt_settings(rs).messages;  // before the loop: allocation is fine here
    rt_applied.store(true, std::memory_order_release);
    rt::prefault_stack();
    uint8_t out[protocol::kMaxMessageSize];
    protocol::WheelCommandMessage cmd;
    uint32_t cmd_seq = 0;
    const int64_t status_every_ns = static_cast<int64_t>(d.status.interval_s * 1e9);
    int64_t next_status_ns = rt::now_ns() + status_every_ns;
    const int64_t end_ns = duration_s > 0.0 ? rt::now_ns() + static_cast<int64_t>(duration_s * 1e9) : 0;
    auto send = [&](const WheelSpeeds& u, protocol::CommandMode mode, uint32_t ps, uint32_t ws) {
      cmd.sequence = cmd_seq++;
      cmd.sender_time_ns = static_cast<uint64_t>(rt::now_ns());
      cmd.right_rad_s = u(0);
      cmd.left_rad_s = u(1);
      cmd.mode = mode;
      cmd.pose_sequence = ps;
      cmd.wheel_sequence = ws;
      const std::size_t n = protocol::encode(cmd, out, sizeof out);
      if (wheel_sock.send_to(out, n, command_ep)) ++stats.commands_sent;
      else ++stats.send_errors;
    };
    timer.start(rt::now_ns() + timer.period_ns());
    while (g_signal.load(std::memory_order_relaxed) == 0) {
      const int64_t deadline = timer.wait();
      const int64_t t0 = rt::now_ns();
      if (end_ns && t0 >= end_ns) break;
      pose_sock.drain([&](const uint8_t* p, std::size_t n, int64_t rx, const auto&) {
        intake.pose_packet(p, n, rx, daemon_s(rx));
      }, 1024);
      wheel_sock.drain([&](const uint8_t* p, std::size_t n, int64_t rx, const auto&) {
        intake.wheel_packet(p, n, rx, daemon_s(rx));
      }, 1024);
      const int64_t t1 = rt::now_ns();
      const CycleResult r = core.cycle(daemon_s(t1));
      const int64_t t2 = rt::now_ns();
      send(r.command, wire_mode(r.state), r.pose_seq, r.wheel_seq);
      const int64_t t3 = rt::now_ns();
      if (r.initialised) {
        // The converged start-up solve is not a real-time cycle: report it apart and re-anchor.
        ++stats.init_cycles;
        stats.init_solve_us_max = std::max(stats.init_solve_us_max, r.solve.solve_time_us);
        Event e;
        e.kind = EventKind::kInitSolve;
        e.time_s = daemon_s(t2);
        e.solve_us = r.solve.solve_time_us;
        e.iterations = r.solve.iterations;
        e.usable = r.solve.usable();
        queue->push(e);
        timer.resync();
      } else {
        const double solve_us = r.solved ? r.solve.solve_time_us : 0.0;
        const double cycle_us = 1e-3 * static_cast<double>(t3 - t0);
        ++stats.cycles;
        stats.cycle.add(cycle_us);
        if (cycle_us >= 1000.0) ++stats.cycles_over_1ms;
        stats.receive.add(1e-3 * static_cast<double>(t1 - t0));
        stats.logic.add(std::max(0.0, 1e-3 * static_cast<double>(t2 - t1) - solve_us));
        if (r.solved) stats.solve.add(solve_us);
        stats.send.add(1e-3 * static_cast<double>(t3 - t2));
        stats.outside_solver.add(std::max(0.0, cycle_us - solve_us));
        stats.wake_latency.add(1e-3 * static_cast<double>(t0 - deadline));
      }
      if (r.mode_changed) {
        Event e;
        e.kind = EventKind::kModeChange;
        e.time_s = r.change.time_s;
        e.from = r.change.from;
        e.to = r.change.to;
        e.reason = r.change.reason;
        e.traj_t_s = r.trajectory_time_s;
        queue->push(e);
      }
      if (t3 >= next_status_ns) {
        next_status_ns += status_every_ns;
        Event e;
        e.kind = EventKind::kStatus;
        e.time_s = daemon_s(t3);
        e.to = r.state;
        e.cycles = stats.cycles;
        e.overruns = timer.overruns();
        e.fallbacks = core.counters().fallbacks;
        e.pose_rejected = intake.pose_counts().rejected();
        e.wheel_rejected = intake.wheel_counts().rejected();
        e.foreign = pose_sock.foreign_dropped() + wheel_sock.foreign_dropped();
        e.cycle_p99_us = stats.cycle.percentile(0.99);
        e.traj_t_s = r.trajectory_time_s;
        queue->push(e);
      }
      heartbeat.fetch_add(1, std::memory_order_relaxed);
      // After the trajectory the loop keeps sending STOP until told to exit: the low-level
      // controller keeps seeing a live command stream.
    }
    // Shutdown: STOP, a few times (UDP may drop one).
    core.request_stop(daemon_s(rt::now_ns()), g_signal.load() ? "signal" : "duration_elapsed");
    for (int i = 0; i < 3; ++i) send(WheelSpeeds::Zero(), protocol::CommandMode::kStop, 0, 0);
    stats.stop_sent = true;
    loop_done.store(true);
  });

  // Slow side: log events, systemd status and watchdog.
  sd_notify(0, "READY=1\nSTATUS=waiting for pose and wheel speeds");
  uint64_t watchdog_us = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_us) > 0;
  long last_beat = -1;
  int64_t next_ping_ns = 0;
  int64_t last_overruns = 0;
  double last_warn_s = 0.0;
  bool printed_rt = false;
  while (!loop_done.load()) {
    Event e;
    bool any = false;
    while (queue->pop(&e)) {
      any = true;
      switch (e.kind) {
        case EventKind::kModeChange:
          log(Level::kInfo, "mode %s -> %s at %.3f s (%s), trajectory time %.3f s", to_string(e.from),
              to_string(e.to), e.time_s, e.reason, e.traj_t_s);
          sd_notifyf(0, "STATUS=%s (%s)", to_string(e.to), e.reason);
          break;
        case EventKind::kInitSolve:
          log(e.usable ? Level::kInfo : Level::kWarn, "start-up solve: %d iterations, %.1f ms%s",
              e.iterations, e.solve_us * 1e-3, e.usable ? "" : " (not usable, retrying)");
          break;
        case EventKind::kStatus:
          log(Level::kDebug,
              "%s t=%.1f s cycles %ld overruns %ld p99 %.0f us fallbacks %ld rejected pose %llu "
              "wheel %llu foreign %ld",
              to_string(e.to), e.traj_t_s, e.cycles, e.overruns, e.cycle_p99_us, e.fallbacks,
              static_cast<unsigned long long>(e.pose_rejected),
              static_cast<unsigned long long>(e.wheel_rejected), e.foreign);
          if (e.overruns > last_overruns && e.time_s - last_warn_s >= d.status.warn_throttle_s) {
            log(Level::kWarn, "%ld overruns in the last %.1f s (%ld in total, cycle p99 %.0f us)",
                e.overruns - last_overruns, e.time_s - last_warn_s, e.overruns, e.cycle_p99_us);
            last_overruns = e.overruns;
            last_warn_s = e.time_s;
          }
          break;
      }
    }
    if (!printed_rt && rt_applied.load(std::memory_order_acquire)) {
      printed_rt = true;
      if (!rt_messages.empty()) log(Level::kWarn, "real-time settings degraded:\n%s", rt_messages.c_str());
    }
    // Watchdog pings at a quarter of the interval, and only while the loop is cycling.
    const long beat = heartbeat.load();
    const int64_t now = rt::now_ns();
    if (watchdog && beat != last_beat && now >= next_ping_ns) {
      sd_notify(0, "WATCHDOG=1");
      next_ping_ns = now + static_cast<int64_t>(watchdog_us) * 250;
      last_beat = beat;
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  loop.join();
  sd_notify(0, "STOPPING=1");
  Event e;
  while (queue->pop(&e))
    if (e.kind == EventKind::kModeChange)
      log(Level::kInfo, "mode %s -> %s at %.3f s (%s)", to_string(e.from), to_string(e.to), e.time_s,
          e.reason);

  protocol::RejectCounters pose_c = intake.pose_counts(), wheel_c = intake.wheel_counts();
  pose_c.count[static_cast<int>(protocol::RejectReason::kForeignSender)] += pose_sock.foreign_dropped();
  wheel_c.count[static_cast<int>(protocol::RejectReason::kForeignSender)] += wheel_sock.foreign_dropped();
  const CoreCounters& cc = core.counters();
  log(Level::kInfo,
      "stopped (%s): %ld cycles, %ld overruns, cycle median %.0f us p99 %.0f us max %.0f us, "
      "pose %s, wheel speeds %s",
      g_signal.load() ? "signal" : "duration", stats.cycles, timer.overruns(), stats.cycle.median(),
      stats.cycle.percentile(0.99), stats.cycle.max_us(), pose_c.to_string().c_str(),
      wheel_c.to_string().c_str());

  if (!summary_path.empty()) {
    std::string j = "{\n";
    j += "  \"solver_backend\": " + json_string(config.solver.backend == SolverBackend::kRti ? "rti" : "ipopt") + ",\n";
    j += "  \"trajectory\": " + json_string(trajectory->name()) + ",\n";
    j += "  \"control_rate_hz\": " + json_number(d.control_rate_hz) + ",\n";
    j += "  \"start_monotonic_ns\": " + std::to_string(t_start_ns) + ",\n";
    j += "  \"cycles\": " + std::to_string(stats.cycles) + ",\n";
    j += "  \"overruns\": " + std::to_string(timer.overruns()) + ",\n";
    j += "  \"skipped_deadlines\": " + std::to_string(timer.skipped()) + ",\n";
    j += "  \"cycles_over_1ms\": " + std::to_string(stats.cycles_over_1ms) + ",\n";
    j += "  \"cycle_time_us\": " + json_latency(stats.cycle) + ",\n";
    j += "  \"share_under_1ms\": " + json_number(stats.cycle.share_under(1000.0)) + ",\n";
    j += "  \"phase_time_us\": {\"receive\": " + json_latency(stats.receive) +
         ",\n    \"estimate_and_logic\": " + json_latency(stats.logic) +
         ",\n    \"solve\": " + json_latency(stats.solve) +
         ",\n    \"send\": " + json_latency(stats.send) +
         ",\n    \"outside_solver\": " + json_latency(stats.outside_solver) +
         ",\n    \"wake_latency\": " + json_latency(stats.wake_latency) + "},\n";
    j += "  \"init_solves\": " + std::to_string(cc.init_solves) + ",\n";
    j += "  \"init_failures\": " + std::to_string(cc.init_failures) + ",\n";
    j += "  \"init_solve_time_us_max\": " + json_number(stats.init_solve_us_max) + ",\n";
    j += "  \"packets\": {\"pose\": " + json_counts(pose_c) + ",\n    \"wheel_speeds\": " +
         json_counts(wheel_c) + "},\n";
    j += "  \"low_quality_poses\": " + std::to_string(intake.low_quality_poses()) + ",\n";
    j += "  \"sequence\": {\"pose_lost\": " + std::to_string(intake.pose_filter().lost()) +
         ", \"pose_restarts\": " + std::to_string(intake.pose_filter().restarts()) +
         ", \"wheel_lost\": " + std::to_string(intake.wheel_filter().lost()) +
         ", \"wheel_restarts\": " + std::to_string(intake.wheel_filter().restarts()) + "},\n";
    j += "  \"backlog_dropped\": {\"pose\": " + std::to_string(cc.pose_backlog_dropped) +
         ", \"wheel_speeds\": " + std::to_string(cc.wheel_backlog_dropped) + "},\n";
    j += "  \"run_cycles\": " + std::to_string(cc.run_cycles) + ",\n";
    j += "  \"odometry_cycles\": " + std::to_string(cc.odometry_cycles) + ",\n";
    j += "  \"fallbacks\": " + std::to_string(cc.fallbacks) + ",\n";
    j += "  \"non_finite_estimates\": " + std::to_string(cc.non_finite_estimates) + ",\n";
    j += "  \"slip_rad_s\": {\"max\": " + json_number(cc.max_slip_rad_s) + ", \"avg\": " +
         json_number(cc.slip_count ? cc.slip_sum_rad_s / cc.slip_count : 0.0) + "},\n";
    j += "  \"commands_sent\": " + std::to_string(stats.commands_sent) + ",\n";
    j += "  \"send_errors\": " + std::to_string(stats.send_errors) + ",\n";
    j += "  \"stop_sent\": " + std::string(stats.stop_sent ? "true" : "false") + ",\n";
    j += "  \"trajectory_time_s\": " + json_number(core.trajectory_time_s()) + ",\n";
    j += "  \"final_state\": " + json_string(to_string(core.state())) + ",\n";
    j += "  \"exit_reason\": " + json_string(g_signal.load() ? "signal" : "duration") + ",\n";
    j += "  \"queue_dropped\": " + std::to_string(queue->dropped()) + ",\n";
    j += "  \"mode_changes_dropped\": " + std::to_string(core.mode_changes_dropped()) + ",\n";
    j += "  \"mode_changes\": [";
    bool first = true;
    for (const ModeChange& m : core.mode_changes()) {
      j += first ? "\n    " : ",\n    ";
      first = false;
      j += "{\"time_s\": " + json_number(m.time_s) + ", \"from\": " + json_string(to_string(m.from)) +
           ", \"to\": " + json_string(to_string(m.to)) + ", \"reason\": " + json_string(m.reason) + "}";
    }
    j += "]\n}\n";
    if (!write_text_file(summary_path, j, &error)) log(Level::kError, "%s", error.c_str());
  }
  delete queue;
  return 0;
}
