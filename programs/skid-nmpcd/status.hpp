// The slow side of skid-nmpcd (docs/daemon.md, "The real-time loop"): logs the loop's events,
// reports READY / STATUS / STOPPING to systemd and pings its watchdog only while the loop is
// cycling. Runs on the main thread beside ControlLoop::run.
#pragma once
#include <functional>

#include "skid-nmpcd/control_loop.hpp"
#include "runtime/log.hpp"
#include "skid/config.hpp"

namespace skid {

// Returns once the loop is done, after STOPPING and the last queued mode changes.
// on_reload (optional): called on this thread for each SIGHUP (reload_requests, signals.hpp).
// ready_at_start: READY=1 as the loop starts (the daemon waits for an operator's Start:
// mission.autostart false), else after the first usable start-up solve (docs/daemon.md, "Health").
void run_status(ControlLoop& loop, const StatusParams& p, Log& log,
                const std::function<void()>& on_reload = {}, bool ready_at_start = false);

}  // namespace skid
