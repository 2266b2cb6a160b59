#include "skid-nmpcd/status.hpp"

#include <systemd/sd-daemon.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

#include "runtime/signals.hpp"
#include "skid-nmpcd/status_text.hpp"

namespace skid {

namespace {

// Logs one event and reports it to systemd; warnings of a kind at most once per warn_throttle_s.
class EventLog {
 public:
  EventLog(const StatusParams& p, Log& log, bool ready) : p_(p), log_(log), ready_(ready) {}
  void operator()(const Event& e) {
    switch (e.kind) {
      case EventKind::kModeChange:
        if (std::isfinite(e.path_error_m))
          log_(LogLevel::kWarn,
               "mode %s -> %s at %.3f s (%s: %.3f m, %.3f rad from the reference), trajectory "
               "time %.3f s",
               to_string(e.from), to_string(e.to), e.time_s, e.reason, e.path_error_m,
               e.path_heading_error_rad, e.traj_t_s);
        else
          log_(LogLevel::kInfo, "mode %s -> %s at %.3f s (%s), trajectory time %.3f s",
               to_string(e.from), to_string(e.to), e.time_s, e.reason, e.traj_t_s);
        if (!fault_) sd_notifyf(0, "STATUS=%s (%s)", to_string(e.to), e.reason);
        break;
      case EventKind::kInitSolve:
        log_(e.usable ? LogLevel::kInfo : LogLevel::kWarn, "start-up solve: %d iterations, %.1f ms%s",
             e.iterations, e.solve_us * 1e-3, e.usable ? "" : " (not usable, retrying)");
        // READY=1 once the controller has converged on real data, unless it was sent at the start
        // (docs/daemon.md, "Health").
        if (e.usable && !ready_) {
          ready_ = true;
          sd_notify(0, "READY=1");
        }
        break;
      case EventKind::kSendFault:
        fault_ = true;
        log_(LogLevel::kError,
             "send fault at %.3f s: daemon.max_send_failures commands failed in a row (%s, %ld "
             "send errors in total); STOP attempted, watchdog pings stopped",
             e.time_s, std::strerror(e.send_errno), e.send_errors);
        sd_notifyf(0, "STATUS=FAULT: commands cannot be sent (%s), %ld send errors",
                   std::strerror(e.send_errno), e.send_errors);
        break;
      case EventKind::kStatus:
        status(e);
        break;
      case EventKind::kStall:
        log_(LogLevel::kWarn, "stall at %.3f s: the loop did not run for %.3f s", e.time_s, e.stall_s);
        break;
      case EventKind::kMissionResult:
        log_(std::strcmp(e.result.outcome, "completed") == 0 ? LogLevel::kInfo : LogLevel::kWarn,
             "mission %s %s at %.3f s (by %s%s%s)", e.result.mission_id.c_str(), e.result.outcome,
             e.time_s, e.result.by.c_str(), *e.result.detail ? ": " : "", e.result.detail);
        break;
      case EventKind::kOperator:
        log_(e.ack.accepted ? LogLevel::kInfo : LogLevel::kWarn, "operator request %llu %s at %.3f s: %s (%s)",
             static_cast<unsigned long long>(e.ack.id), e.ack.accepted ? "accepted" : "refused", e.time_s,
             e.ack.detail, to_string(e.ack.state));
        break;
    }
  }
  bool ready() const { return ready_; }

 private:
  void status(const Event& e) {
    log_(LogLevel::kDebug,
         "%s t=%.1f s error %.3f m cycles %ld overruns %ld p99 %.0f us fallbacks %ld rejected pose "
         "%llu wheel %llu (bad_auth %llu) foreign %ld send errors %ld %s",
         mode_text(e.to, e.gate).c_str(), e.traj_t_s, e.error_m, e.cycles, e.overruns,
         e.cycle_p99_us, e.fallbacks, static_cast<unsigned long long>(e.pose_rejected),
         static_cast<unsigned long long>(e.wheel_rejected),
         static_cast<unsigned long long>(e.bad_auth), e.foreign, e.send_errors,
         estimator_text(e.estimator).c_str());
    sd_notifyf(0, "STATUS=%s", status_text(e).c_str());
    gate(e.gate);
    if (e.overruns > last_overruns_ && throttle_ok(e.time_s, &last_overrun_warn_s_)) {
      log_(LogLevel::kWarn, "%ld overruns since the last warning (%ld in total, cycle p99 %.0f us)",
           e.overruns - last_overruns_, e.overruns, e.cycle_p99_us);
      last_overruns_ = e.overruns;
    }
    if (e.send_errors > last_send_errors_ && throttle_ok(e.time_s, &last_send_warn_s_)) {
      log_(LogLevel::kWarn, "%ld command sends failed since the last warning (%ld in total): %s",
           e.send_errors - last_send_errors_, e.send_errors, std::strerror(e.send_errno));
      last_send_errors_ = e.send_errors;
    }
  }
  // The start gate in the log: once when a hold begins or its reason changes, once when it ends.
  void gate(const GateHold& g) {
    if (!g.reason) return;
    const bool known = g.start_s == hold_start_s_;
    if (g.open && (!known || std::strcmp(g.reason, hold_reason_) != 0)) {
      log_(LogLevel::kWarn,
           "start gate holds at %.3f s: %s (platform %.2f m, %.2f rad from the reference at "
           "trajectory time %.3f s); RUN once it is within the limits",
           g.end_s, gate_text(g).c_str(), g.position_error_m, g.heading_error_rad, g.join_time_s);
      hold_start_s_ = g.start_s;
      hold_reason_ = g.reason;
      hold_logged_end_ = false;
    } else if (!g.open && (!known || !hold_logged_end_)) {  // also a hold between two records
      log_(LogLevel::kInfo, "start gate %s after holding %.1f s (last: %s)",
           g.passed ? "passed" : "given up on a stop request", g.held_s(), gate_text(g).c_str());
      hold_start_s_ = g.start_s;
      hold_reason_ = g.reason;
      hold_logged_end_ = true;
    }
  }
  bool throttle_ok(double now_s, double* last_s) const {
    if (now_s - *last_s < p_.warn_throttle_s) return false;
    *last_s = now_s;
    return true;
  }

  const StatusParams& p_;
  Log& log_;
  bool ready_, fault_ = false;
  long last_overruns_ = 0, last_send_errors_ = 0;
  double last_overrun_warn_s_ = -1e300, last_send_warn_s_ = -1e300;
  double hold_start_s_ = -1e300;  // the hold last logged
  const char* hold_reason_ = nullptr;
  bool hold_logged_end_ = false;
};

}  // namespace

void run_status(ControlLoop& loop, const StatusParams& p, Log& log,
                const std::function<void()>& on_reload, bool ready_at_start) {
  long reloads = reload_requests();
  // Waiting for an operator's Start, the daemon is ready once it serves: systemctl start returns
  // and the units after it (skid-view) start, before any mission runs.
  if (ready_at_start) sd_notify(0, "READY=1\nSTATUS=waiting for an operator's Start");
  else sd_notify(0, "STATUS=waiting for pose and wheel speeds");
  uint64_t watchdog_us = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_us) > 0;
  // Pings a quarter interval apart; the thread wakes at least that often (WatchdogSec down to
  // 10 ms: every 2.5 ms) and every 20 ms otherwise, for the loop's events.
  const int64_t ping_every_ns = static_cast<int64_t>(watchdog_us) * 250;
  const int64_t wait_ns = watchdog ? std::clamp<int64_t>(ping_every_ns, 100'000, 20'000'000)
                                   : 20'000'000;
  int64_t next_ping_ns = 0;
  EventLog log_event(p, log, ready_at_start);
  long last_beat = -1;
  bool printed_rt = false;
  while (!loop.done()) {
    Event e;
    while (loop.events().pop(&e)) log_event(e);
    if (!printed_rt && loop.rt_messages()) {
      printed_rt = true;
      if (!loop.rt_messages()->empty())
        log(LogLevel::kWarn, "real-time settings degraded:\n%s", loop.rt_messages()->c_str());
    }
    // Watchdog pings only while the loop is healthy: its cycles advance and its commands go out.
    const long beat = loop.heartbeat();
    const int64_t now = rt::now_ns();
    if (watchdog && beat != last_beat && !loop.send_fault() && now >= next_ping_ns) {
      sd_notify(0, "WATCHDOG=1");
      next_ping_ns = now + ping_every_ns;
      last_beat = beat;
    }
    if (on_reload && reload_requests() != reloads) {
      reloads = reload_requests();
      sd_notify(0, "RELOADING=1");
      on_reload();
      sd_notify(0, "READY=1");
    }
    std::this_thread::sleep_for(std::chrono::nanoseconds(wait_ns));
  }
  sd_notify(0, "STOPPING=1");
  Event e;
  while (loop.events().pop(&e))
    if (e.kind == EventKind::kModeChange)
      log(LogLevel::kInfo, "mode %s -> %s at %.3f s (%s)", to_string(e.from), to_string(e.to),
          e.time_s, e.reason);
}

}  // namespace skid
