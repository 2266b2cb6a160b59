#include "status.hpp"

#include <systemd/sd-daemon.h>

#include <chrono>
#include <thread>

namespace skid {

namespace {

// Logs one event; overrun warnings at most once per warn_throttle_s.
class EventLog {
 public:
  EventLog(const StatusParams& p, Log& log) : p_(p), log_(log) {}
  void operator()(const Event& e) {
    switch (e.kind) {
      case EventKind::kModeChange:
        log_(LogLevel::kInfo, "mode %s -> %s at %.3f s (%s), trajectory time %.3f s",
             to_string(e.from), to_string(e.to), e.time_s, e.reason, e.traj_t_s);
        sd_notifyf(0, "STATUS=%s (%s)", to_string(e.to), e.reason);
        break;
      case EventKind::kInitSolve:
        log_(e.usable ? LogLevel::kInfo : LogLevel::kWarn, "start-up solve: %d iterations, %.1f ms%s",
             e.iterations, e.solve_us * 1e-3, e.usable ? "" : " (not usable, retrying)");
        break;
      case EventKind::kStatus:
        log_(LogLevel::kDebug,
             "%s t=%.1f s cycles %ld overruns %ld p99 %.0f us fallbacks %ld rejected pose %llu "
             "wheel %llu foreign %ld",
             to_string(e.to), e.traj_t_s, e.cycles, e.overruns, e.cycle_p99_us, e.fallbacks,
             static_cast<unsigned long long>(e.pose_rejected),
             static_cast<unsigned long long>(e.wheel_rejected), e.foreign);
        if (e.overruns > last_overruns_ && e.time_s - last_warn_s_ >= p_.warn_throttle_s) {
          log_(LogLevel::kWarn, "%ld overruns in the last %.1f s (%ld in total, cycle p99 %.0f us)",
               e.overruns - last_overruns_, e.time_s - last_warn_s_, e.overruns, e.cycle_p99_us);
          last_overruns_ = e.overruns;
          last_warn_s_ = e.time_s;
        }
        break;
    }
  }

 private:
  const StatusParams& p_;
  Log& log_;
  long last_overruns_ = 0;
  double last_warn_s_ = 0.0;
};

}  // namespace

void run_status(ControlLoop& loop, const StatusParams& p, Log& log) {
  sd_notify(0, "READY=1\nSTATUS=waiting for pose and wheel speeds");
  uint64_t watchdog_us = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_us) > 0;
  EventLog log_event(p, log);
  long last_beat = -1;
  int64_t next_ping_ns = 0;
  bool printed_rt = false;
  while (!loop.done()) {
    Event e;
    bool any = false;
    while (loop.events().pop(&e)) {
      any = true;
      log_event(e);
    }
    if (!printed_rt && loop.rt_messages()) {
      printed_rt = true;
      if (!loop.rt_messages()->empty())
        log(LogLevel::kWarn, "real-time settings degraded:\n%s", loop.rt_messages()->c_str());
    }
    // Watchdog pings at a quarter of the interval, and only while the loop is cycling.
    const long beat = loop.heartbeat();
    const int64_t now = rt::now_ns();
    if (watchdog && beat != last_beat && now >= next_ping_ns) {
      sd_notify(0, "WATCHDOG=1");
      next_ping_ns = now + static_cast<int64_t>(watchdog_us) * 250;
      last_beat = beat;
    }
    if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  sd_notify(0, "STOPPING=1");
  Event e;
  while (loop.events().pop(&e))
    if (e.kind == EventKind::kModeChange)
      log(LogLevel::kInfo, "mode %s -> %s at %.3f s (%s)", to_string(e.from), to_string(e.to),
          e.time_s, e.reason);
}

}  // namespace skid
