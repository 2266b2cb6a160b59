// skid-nmpcd's run summary (--summary-json; fields in docs/daemon.md, "Summary"): collected
// from the loop, the core and the intake after the loop has stopped, written as JSON.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "skid-nmpcd/control_loop.hpp"
#include "daemon_core/core.hpp"
#include "daemon_core/gate_summary.hpp"
#include "runtime/summary_json.hpp"

namespace skid {

struct DaemonSummary {
  std::string solver_backend, trajectory;
  double trajectory_duration_s = 0.0;
  std::string solver_threading = "sync";  // solver.threading
  // solver.threading: async only (docs/daemon.md, "Solver threading").
  struct Async {
    long solves = 0, failed_solves = 0, adopted_starts = 0, solver_late_ticks = 0;
    long plans_taken = 0, stale_cycles = 0, start_plan_cycles = 0;
    LatencySummary solve_time_us, plan_age_us, delay_us;
  };
  bool has_async = false;
  Async async;
  double control_rate_hz = 0.0;
  int64_t start_monotonic_ns = 0;  // mode-change times are seconds after it (CLOCK_MONOTONIC)
  long cycles = 0, overruns = 0, skipped_deadlines = 0, cycles_over_1ms = 0;
  LatencySummary cycle_time_us;
  double share_under_1ms = 0.0;
  struct Phases {
    LatencySummary receive, estimate_and_logic, solve, send, outside_solver, wake_latency;
  } phase_time_us;
  Json cycle_time_cdf, wake_latency_cdf;  // json_cdf: the distributions behind the figures
  long init_solves = 0, init_failures = 0;
  double init_solve_time_us_max = 0.0;
  // Per stream, foreign senders dropped at the socket included.
  protocol::RejectCounters pose_packets, wheel_packets;
  long low_quality_poses = 0;
  uint64_t pose_lost = 0, pose_restarts = 0, wheel_lost = 0, wheel_restarts = 0;
  long pose_backlog_dropped = 0, wheel_backlog_dropped = 0;
  long run_cycles = 0, odometry_cycles = 0, fallbacks = 0, non_finite_estimates = 0;
  long reference_outside_cycles = 0;  // CoreCounters: the reference undrivable with the slip
  double reference_excess_max_rad_s = 0.0;
  // Trajectory-time stretches [begin, end] where the lower wheel bound is released towards a
  // rest (skid/wheel_floor.hpp); end +inf: to the end of the path.
  std::vector<std::array<double, 2>> floor_releases;
  double slip_max_rad_s = 0.0, slip_avg_rad_s = 0.0;
  // The estimator over the run (EstimatorReport, docs/estimation.md): the slip and fix noise of
  // the newest filter that had a pose, the counters over all of them.
  EstimatorReport estimator;
  long commands_sent = 0, send_errors = 0;
  long max_send_failures_in_row = 0;
  bool send_fault = false;  // daemon.max_send_failures in a row (docs/daemon.md, "Health")
  long stalls = 0;
  double stall_max_s = 0.0;
  long pose_kernel_dropped = 0, wheel_kernel_dropped = 0;  // SO_RXQ_OVFL
  long pose_untimestamped = 0, wheel_untimestamped = 0;    // no kernel receive time
  int pose_receive_buffer_bytes = 0, wheel_receive_buffer_bytes = 0;  // SO_RCVBUF granted
  bool stop_sent = false;
  double trajectory_time_s = 0.0;
  double schedule_lag_s = 0.0, schedule_lag_max_s = 0.0;  // CoreCounters
  // Off-path guard (CoreCounters; docs/safety.md, "Off-path guard").
  double path_error_max_m = 0.0, path_heading_error_max_rad = 0.0;
  long off_path_trips = 0;
  double off_path_error_m = 0.0, off_path_heading_error_rad = 0.0;
  // Recoveries' rejoin and clock ramp (CoreCounters; docs/safety.md, "Recovery and the
  // trajectory clock").
  long clock_ramps = 0;
  double clock_ramp_lost_s = 0.0, rejoin_advance_s = 0.0;
  GateSummary gate;
  std::string final_state;
  std::string exit_reason;  // "signal" or "duration"
  long queue_dropped = 0, mode_changes_dropped = 0;
  std::vector<ModeChange> mode_changes;
  // Each mission's end (docs/operator.md, "Lifecycle"), in order.
  std::vector<MissionResult> missions;
  long missions_dropped = 0;
};

// The core's part of the summary (counters, gate, estimator, modes, trajectory time): after the
// loop's final STOP, as make_summary calls it.
void add_core(const DaemonCore& core, DaemonSummary* s);
// After loop.done(). `io` are the loop's sockets (their foreign-sender counts).
DaemonSummary make_summary(const ControlLoop& loop, const DaemonCore& core, const PacketIntake& intake,
                           const LoopSockets& io);
Json to_json(const DaemonSummary& s);
// The summary's `estimator` object (docs/daemon.md, "Summary").
Json to_json(const EstimatorReport& e);

}  // namespace skid
