#include "skid-nmpcd/daemon_summary.hpp"

#include <cmath>

#include "runtime/core_json.hpp"
#include "runtime/signals.hpp"

namespace skid {

void add_core(const DaemonCore& core, DaemonSummary* out) {
  DaemonSummary& s = *out;
  const CoreCounters& cc = core.counters();
  s.init_solves = cc.init_solves;
  s.init_failures = cc.init_failures;
  s.pose_backlog_dropped = cc.pose_backlog_dropped;
  s.wheel_backlog_dropped = cc.wheel_backlog_dropped;
  s.run_cycles = cc.run_cycles;
  s.odometry_cycles = cc.odometry_cycles;
  s.reference_outside_cycles = cc.reference_outside_cycles;
  s.reference_excess_max_rad_s = cc.reference_excess_max_rad_s;
  if (core.has_mission()) {  // the mission the core has at the end (none after an abort)
    const WheelFloor& f = core.controller().wheel_floor();
    for (const WheelFloor::Rest& r : f.rests())
      s.floor_releases.push_back({f.release_begin_s(r), f.release_end_s(r)});
  }
  s.fallbacks = cc.fallbacks;
  s.non_finite_estimates = cc.non_finite_estimates;
  s.slip_max_rad_s = cc.max_slip_rad_s;
  s.slip_avg_rad_s = cc.slip_count ? cc.slip_sum_rad_s / cc.slip_count : 0.0;
  s.estimator = core.estimator_report();
  s.trajectory_time_s = core.trajectory_time_s();
  s.schedule_lag_s = cc.schedule_lag_s;
  s.schedule_lag_max_s = cc.schedule_lag_max_s;
  s.path_error_max_m = cc.path_error_max_m;
  s.path_heading_error_max_rad = cc.path_heading_error_max_rad;
  s.off_path_trips = cc.off_path_trips;
  s.off_path_error_m = cc.off_path_error_m;
  s.off_path_heading_error_rad = cc.off_path_heading_error_rad;
  s.clock_ramps = cc.clock_ramps;
  s.clock_ramp_lost_s = cc.clock_ramp_lost_s;
  s.rejoin_advance_s = cc.rejoin_advance_s;
  s.gate = gate_summary(core);
  s.final_state = to_string(core.state());
  s.mode_changes_dropped = core.mode_changes_dropped();
  s.mode_changes = core.mode_changes();
  s.missions = core.results();
  s.missions_dropped = core.results_dropped();
}

DaemonSummary make_summary(const ControlLoop& loop, const DaemonCore& core, const PacketIntake& intake,
                           const LoopSockets& io) {
  DaemonSummary s;
  add_core(core, &s);
  const LoopStats& st = loop.stats();
  s.start_monotonic_ns = loop.start_ns();
  s.cycles = st.cycles;
  s.overruns = loop.timer().overruns();
  s.skipped_deadlines = loop.timer().skipped();
  s.cycles_over_1ms = st.cycles_over_1ms;
  s.cycle_time_us = summarize(st.cycle);
  s.share_under_1ms = st.cycle.share_under(1000.0);
  s.phase_time_us = {summarize(st.receive), summarize(st.logic), summarize(st.solve),
                     summarize(st.send), summarize(st.outside_solver), summarize(st.wake_latency)};
  s.cycle_time_cdf = json_cdf(st.cycle);
  s.wake_latency_cdf = json_cdf(st.wake_latency);
  s.init_solve_time_us_max = st.init_solve_us_max;
  s.pose_packets = intake.pose_counts();
  s.wheel_packets = intake.wheel_counts();
  s.pose_packets.count[static_cast<int>(protocol::RejectReason::kForeignSender)] += io.pose->foreign_dropped();
  s.wheel_packets.count[static_cast<int>(protocol::RejectReason::kForeignSender)] += io.wheel->foreign_dropped();
  s.low_quality_poses = intake.low_quality_poses();
  s.pose_lost = intake.pose_filter().lost();
  s.pose_restarts = intake.pose_filter().restarts();
  s.wheel_lost = intake.wheel_filter().lost();
  s.wheel_restarts = intake.wheel_filter().restarts();
  s.commands_sent = st.commands_sent;
  s.send_errors = st.send_errors;
  s.max_send_failures_in_row = st.max_send_failures_in_row;
  s.send_fault = st.send_fault;
  s.stalls = st.stalls;
  s.stall_max_s = st.stall_max_s;
  s.pose_kernel_dropped = io.pose->kernel_dropped();
  s.wheel_kernel_dropped = io.wheel->kernel_dropped();
  s.pose_untimestamped = io.pose->untimestamped();
  s.wheel_untimestamped = io.wheel->untimestamped();
  s.pose_receive_buffer_bytes = io.pose->receive_buffer_granted();
  s.wheel_receive_buffer_bytes = io.wheel->receive_buffer_granted();
  s.stop_sent = st.stop_sent;
  s.exit_reason = stop_signal() ? "signal" : "duration";
  s.queue_dropped = loop.events().dropped();
  if (const AsyncSolver* a = loop.async()) {
    s.has_async = true;
    s.async.solves = a->worker.solves();
    s.async.failed_solves = a->worker.failed_solves();
    s.async.adopted_starts = a->worker.adopted_starts();
    s.async.solver_late_ticks = loop.solver_overruns();
    s.async.plans_taken = a->command.plans_taken();
    s.async.stale_cycles = a->command.stale_cycles();
    s.async.start_plan_cycles = a->command.start_plan_cycles();
    s.async.solve_time_us = summarize(a->worker.solve_time_us());
    s.async.plan_age_us = summarize(a->command.plan_age_us());
    s.async.delay_us = summarize(a->worker.delay_us());
  }
  return s;
}

Json to_json(const EstimatorReport& e) {
  const auto slip = [](const ModelSlip& m) {
    return Json{{"radius_scale", m.radius_scale}, {"icr_expansion", m.icr_expansion},
                {"lateral_slip_gain", m.lateral_slip_gain}};
  };
  return Json{{"has_pose", e.has_pose},
              {"radius_scale", e.model_slip.radius_scale},
              {"icr_expansion", e.model_slip.icr_expansion},
              {"lateral_slip_gain", e.model_slip.lateral_slip_gain},
              {"filter_slip", slip(e.filter_slip)},
              {"pose_std_m", e.pose_std_m}, {"heading_std_rad", e.heading_std_rad},
              {"fix_noise_m", e.fix_noise_m}, {"fix_noise_rad", e.fix_noise_rad},
              {"fixes_used", e.fixes_used}, {"fixes_rejected", e.fixes_rejected},
              {"gate_resets", e.gate_resets}, {"longest_gated_run", e.longest_gated_run},
              {"longest_gated_run_s", e.longest_gated_run_s}, {"odometry_s", e.odometry_s},
              {"restarts", e.restarts}};
}

Json to_json(const DaemonSummary& s) {
  Json j;
  j["solver_backend"] = s.solver_backend;
  j["solver_threading"] = s.solver_threading;
  if (s.has_async) {
    const DaemonSummary::Async& a = s.async;
    j["async"] = Json{{"solves", a.solves}, {"failed_solves", a.failed_solves},
                      {"adopted_starts", a.adopted_starts}, {"solver_late_ticks", a.solver_late_ticks},
                      {"plans_taken", a.plans_taken}, {"stale_cycles", a.stale_cycles},
                      {"start_plan_cycles", a.start_plan_cycles},
                      {"solve_time_us", json_latency(a.solve_time_us)},
                      {"plan_age_us", json_latency(a.plan_age_us)},
                      {"delay_us", json_latency(a.delay_us)}};
  }
  j["trajectory"] = s.trajectory;
  j["trajectory_duration_s"] = s.trajectory_duration_s;
  j["control_rate_hz"] = s.control_rate_hz;
  j["start_monotonic_ns"] = s.start_monotonic_ns;
  j["cycles"] = s.cycles;
  j["overruns"] = s.overruns;
  j["skipped_deadlines"] = s.skipped_deadlines;
  j["cycles_over_1ms"] = s.cycles_over_1ms;
  j["cycle_time_us"] = json_latency(s.cycle_time_us);
  j["share_under_1ms"] = s.share_under_1ms;
  const DaemonSummary::Phases& p = s.phase_time_us;
  j["phase_time_us"] = Json{{"receive", json_latency(p.receive)},
                            {"estimate_and_logic", json_latency(p.estimate_and_logic)},
                            {"solve", json_latency(p.solve)},
                            {"send", json_latency(p.send)},
                            {"outside_solver", json_latency(p.outside_solver)},
                            {"wake_latency", json_latency(p.wake_latency)}};
  j["cdf_us"] = Json{{"cycle_time", s.cycle_time_cdf}, {"wake_latency", s.wake_latency_cdf}};
  j["init_solves"] = s.init_solves;
  j["init_failures"] = s.init_failures;
  j["init_solve_time_us_max"] = s.init_solve_time_us_max;
  j["packets"] = Json{{"pose", json_counts(s.pose_packets)}, {"wheel_speeds", json_counts(s.wheel_packets)}};
  j["low_quality_poses"] = s.low_quality_poses;
  j["sequence"] = Json{{"pose_lost", s.pose_lost}, {"pose_restarts", s.pose_restarts},
                       {"wheel_lost", s.wheel_lost}, {"wheel_restarts", s.wheel_restarts}};
  j["backlog_dropped"] = Json{{"pose", s.pose_backlog_dropped}, {"wheel_speeds", s.wheel_backlog_dropped}};
  j["run_cycles"] = s.run_cycles;
  j["odometry_cycles"] = s.odometry_cycles;
  j["reference_outside_bounds"] = Json{{"cycles", s.reference_outside_cycles},
                                       {"max_excess_rad_s", s.reference_excess_max_rad_s}};
  // null: to the end of the path (the rest lasts).
  Json releases = Json::array();
  for (const auto& r : s.floor_releases)
    releases.push_back(Json::array({r[0], std::isfinite(r[1]) ? Json(r[1]) : Json(nullptr)}));
  j["wheel_floor_releases_s"] = releases;
  j["fallbacks"] = s.fallbacks;
  j["non_finite_estimates"] = s.non_finite_estimates;
  j["slip_rad_s"] = Json{{"max", s.slip_max_rad_s}, {"avg", s.slip_avg_rad_s}};
  j["estimator"] = to_json(s.estimator);
  j["commands_sent"] = s.commands_sent;
  j["send_errors"] = s.send_errors;
  j["max_send_failures_in_row"] = s.max_send_failures_in_row;
  j["send_fault"] = s.send_fault;
  j["stalls"] = s.stalls;
  j["stall_max_s"] = s.stall_max_s;
  j["kernel_dropped"] = Json{{"pose", s.pose_kernel_dropped}, {"wheel_speeds", s.wheel_kernel_dropped}};
  j["untimestamped"] = Json{{"pose", s.pose_untimestamped}, {"wheel_speeds", s.wheel_untimestamped}};
  j["receive_buffer_bytes"] =
      Json{{"pose", s.pose_receive_buffer_bytes}, {"wheel_speeds", s.wheel_receive_buffer_bytes}};
  j["stop_sent"] = s.stop_sent;
  j["trajectory_time_s"] = s.trajectory_time_s;
  j["schedule_lag_s"] = Json{{"final", s.schedule_lag_s}, {"max", s.schedule_lag_max_s}};
  j["gate"] = to_json(s.gate);
  j["path_guard"] = Json{{"error_max_m", s.path_error_max_m},
                         {"heading_error_max_rad", s.path_heading_error_max_rad},
                         {"trips", s.off_path_trips},
                         {"trip_error_m", s.off_path_error_m},
                         {"trip_heading_error_rad", s.off_path_heading_error_rad}};
  j["recovery"] = Json{{"clock_ramps", s.clock_ramps},
                       {"clock_ramp_lost_s", s.clock_ramp_lost_s},
                       {"rejoin_advance_s", s.rejoin_advance_s}};
  j["final_state"] = s.final_state;
  j["exit_reason"] = s.exit_reason;
  j["queue_dropped"] = s.queue_dropped;
  j["mode_changes_dropped"] = s.mode_changes_dropped;
  j["mode_changes"] = json_mode_changes(s.mode_changes);
  Json missions = Json::array();
  for (const MissionResult& m : s.missions)
    missions.push_back(Json{{"mission_id", m.mission_id.c_str()}, {"outcome", m.outcome},
                            {"by", m.by.c_str()}, {"detail", m.detail}, {"time_s", m.time_s}});
  j["missions"] = missions;
  j["missions_dropped"] = s.missions_dropped;
  return j;
}

}  // namespace skid
