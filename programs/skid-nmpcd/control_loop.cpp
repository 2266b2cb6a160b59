#include "skid-nmpcd/control_loop.hpp"

#include <unistd.h>

#include <algorithm>
#include <memory>
#include <sstream>

#include "runtime/signals.hpp"

namespace skid {

ControlLoop::ControlLoop(const DaemonParams& d, DaemonCore* core, PacketIntake* intake,
                         const LoopSockets& io, OperatorLink* link, AsyncSolver* async)
    : d_(d),
      core_(core),
      intake_(intake),
      io_(io),
      link_(link),
      async_(async),
      start_ns_(rt::now_ns()),
      timer_(static_cast<int64_t>(1e9 / d.control_rate_hz + 0.5)),
      stats_(d.histogram_max_us) {}

void ControlLoop::send(const CycleResult& r, int64_t now_ns) {
  const protocol::WheelCommandMessage cmd =
      make_command(r, command_seq_++, static_cast<uint64_t>(now_ns));
  const std::size_t n = protocol::encode(cmd, out_, sizeof out_, intake_->auth_key());
  if (io_.wheel->send_to(out_, n, io_.command)) {
    ++stats_.commands_sent;
    stats_.send_failures_in_row = 0;
    return;
  }
  ++stats_.send_errors;
  stats_.max_send_failures_in_row = std::max(stats_.max_send_failures_in_row, ++stats_.send_failures_in_row);
  if (stats_.send_failures_in_row < d_.max_send_failures || stats_.send_fault) return;
  // The platform no longer hears us (docs/daemon.md, "Health"): latch STOP in the core (the next
  // sends are STOP attempts), stop the watchdog pings and tell the status side once.
  stats_.send_fault = true;
  send_fault_.store(true, std::memory_order_relaxed);
  core_->request_stop(daemon_s(now_ns), "send_fault");
  Event e;
  e.kind = EventKind::kSendFault;
  e.time_s = daemon_s(now_ns);
  e.send_errors = stats_.send_errors;
  e.send_errno = io_.wheel->last_send_errno();
  e.send_fault = true;
  events_.push(e);
}

void ControlLoop::note_stall(int64_t t0) {
  const int64_t gap = t0 - last_cycle_start_ns_;
  const bool stall = last_cycle_start_ns_ != 0 && rt::ns_to_s(gap) > d_.wheel_timeout_s;
  last_cycle_start_ns_ = t0;
  if (!stall) return;
  // Nothing else to do here: the samples read next carry their kernel receive times, so the
  // core sees them as old as they are (docs/daemon.md, "Sockets and clocks").
  ++stats_.stalls;
  stats_.stall_max_s = std::max(stats_.stall_max_s, rt::ns_to_s(gap));
  Event e;
  e.kind = EventKind::kStall;
  e.time_s = daemon_s(t0);
  e.stall_s = rt::ns_to_s(gap);
  events_.push(e);
}

void ControlLoop::record_times(const CycleResult& r, int64_t deadline, int64_t t0, int64_t t1,
                               int64_t t2, int64_t t3) {
  const double solve_us = r.solved ? r.solve.solve_time_us : 0.0;
  const double cycle_us = 1e-3 * static_cast<double>(t3 - t0);
  ++stats_.cycles;
  stats_.cycle.add(cycle_us);
  if (cycle_us >= 1000.0) ++stats_.cycles_over_1ms;
  stats_.receive.add(1e-3 * static_cast<double>(t1 - t0));
  stats_.logic.add(std::max(0.0, 1e-3 * static_cast<double>(t2 - t1) - solve_us));
  if (r.solved) stats_.solve.add(solve_us);
  stats_.send.add(1e-3 * static_cast<double>(t3 - t2));
  stats_.outside_solver.add(std::max(0.0, cycle_us - solve_us));
  stats_.wake_latency.add(1e-3 * static_cast<double>(t0 - deadline));
}

void ControlLoop::push_events(const CycleResult& r, int64_t t2, int64_t t3) {
  if (r.initialised) {
    Event e;
    e.kind = EventKind::kInitSolve;
    e.time_s = daemon_s(t2);
    e.solve_us = r.solve.solve_time_us;
    e.iterations = r.solve.iterations;
    e.usable = r.solve.usable();
    events_.push(e);
  }
  if (r.mode_changed) {
    Event e;
    e.kind = EventKind::kModeChange;
    e.time_s = r.change.time_s;
    e.from = r.change.from;
    e.to = r.change.to;
    e.reason = r.change.reason;
    e.traj_t_s = r.trajectory_time_s;
    e.path_error_m = r.change.path_error_m;
    e.path_heading_error_rad = r.change.path_heading_error_rad;
    events_.push(e);
  }
  if (t3 >= next_status_ns_) {
    next_status_ns_ += status_every_ns_;
    Event e;
    e.kind = EventKind::kStatus;
    e.time_s = daemon_s(t3);
    e.to = r.state;
    e.cycles = stats_.cycles;
    e.overruns = timer_.overruns();
    e.fallbacks = core_->counters().fallbacks;
    e.pose_rejected = intake_->pose_counts().rejected();
    e.bad_auth = intake_->bad_auth();
    e.wheel_rejected = intake_->wheel_counts().rejected();
    e.foreign = io_.pose->foreign_dropped() + io_.wheel->foreign_dropped();
    e.cycle_p99_us = stats_.cycle.percentile(0.99);
    cycle_p99_us_ = e.cycle_p99_us;  // for the snapshots (a percentile walks the histogram)
    e.traj_t_s = r.trajectory_time_s;
    e.send_errors = stats_.send_errors;
    e.send_errno = io_.wheel->last_send_errno();
    e.send_fault = stats_.send_fault;
    e.gate = core_->gate_hold();
    e.estimator = core_->estimator_report();
    if (core_->has_mission() && core_->estimator().has_pose() && r.state != State::kWaitData) {
      // Once per status interval: the estimated position against the reference of this command.
      const Pose est = core_->estimator().estimate(daemon_s(t3));
      const Trajectory& traj = *core_->mission()->trajectory;
      e.error_m = (est.head<2>() - traj.sample(r.trajectory_time_s).pose.head<2>()).norm();
    }
    events_.push(e);
  }
}

void ControlLoop::answer_operator(const CycleResult& r, int64_t t3) {
  if (r.acked) {
    link_->acks.push(r.ack);
    Event e;
    e.kind = EventKind::kOperator;
    e.time_s = daemon_s(t3);
    e.ack = r.ack;
    events_.push(e);
  }
  for (Mission* m : r.retired)
    if (m && !link_->retired.push(m)) ++missions_unreturned_;  // never freed on the loop
  if (r.result_ready) {
    Event e;
    e.kind = EventKind::kMissionResult;
    e.time_s = r.result.time_s;
    e.result = r.result;
    events_.push(e);
  }
  if (stats_.cycles % kSnapshotEvery != 0 && !r.mode_changed && !r.acked) return;
  LoopSnapshot& s = link_->snapshot.back();
  core_->fill_snapshot(daemon_s(t3), &s);
  ++snapshot_sequence_;
  s.sequence = snapshot_sequence_;
  s.cycles = stats_.cycles;
  s.overruns = timer_.overruns();
  s.cycle_p99_us = cycle_p99_us_;
  s.cycle_max_us = stats_.cycle.max_us();
  link_->snapshot.publish();
}

void ControlLoop::run(double duration_s) {
  rt::RtSettings rs;
  rs.fifo_priority = d_.realtime.fifo_priority;
  rs.cpu = d_.realtime.cpu_affinity;
  rs.lock_memory = d_.realtime.lock_memory;
  rt_messages_ = rt::apply_rt_settings(rs).messages;  // before the loop: allocation is fine here
  std::unique_ptr<SolverThread> solver;
  if (async_) {
    // Its own priority and CPU (solver.async); started before the first cycle can hand it work.
    const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    solver = std::make_unique<SolverThread>(
        &async_->worker, solver_rt_settings(async_->options, rs.cpu, static_cast<int>(cpus)),
        timer_.period_ns(), start_ns_);
    solver->start();
    std::istringstream lines(solver->rt_messages());
    for (std::string line; std::getline(lines, line);) rt_messages_ += "solver thread: " + line + "\n";
  }
  rt_applied_.store(true, std::memory_order_release);
  rt::prefault_stack();
  status_every_ns_ = static_cast<int64_t>(d_.status.interval_s * 1e9);
  next_status_ns_ = rt::now_ns() + status_every_ns_;
  const int64_t end_ns = duration_s > 0.0 ? rt::now_ns() + static_cast<int64_t>(duration_s * 1e9) : 0;
  timer_.start(rt::now_ns() + timer_.period_ns());
  while (stop_signal() == 0) {
    const int64_t deadline = timer_.wait();
    const int64_t t0 = rt::now_ns();
    if (end_ns && t0 >= end_ns) break;
    note_stall(t0);
    io_.pose->drain([&](const uint8_t* p, std::size_t n, int64_t rx, const auto&) {
      intake_->pose_packet(p, n, rx, daemon_s(rx));
    }, 1024);
    io_.wheel->drain([&](const uint8_t* p, std::size_t n, int64_t rx, const auto&) {
      intake_->wheel_packet(p, n, rx, daemon_s(rx));
    }, 1024);
    if (link_ && !core_->request_pending()) {
      OperatorRequest q;
      if (link_->requests.pop(&q)) core_->take_request(q);
    }
    const int64_t t1 = rt::now_ns();
    const CycleResult r = core_->cycle(daemon_s(t1));
    const int64_t t2 = rt::now_ns();
    send(r, t2);
    const int64_t t3 = rt::now_ns();
    if (r.initialised) {
      // The converged start-up solve is not a real-time cycle: report it apart and re-anchor.
      ++stats_.init_cycles;
      stats_.init_solve_us_max = std::max(stats_.init_solve_us_max, r.solve.solve_time_us);
      timer_.resync();
    } else {
      record_times(r, deadline, t0, t1, t2, t3);
    }
    push_events(r, t2, t3);
    if (link_) answer_operator(r, t3);
    heartbeat_.fetch_add(1, std::memory_order_relaxed);
    // After the trajectory the loop keeps sending STOP until told to exit: the low-level
    // controller keeps seeing a live command stream.
  }
  if (solver) {
    solver->stop();
    solver_overruns_ = solver->overruns();
  }
  core_->request_stop(daemon_s(rt::now_ns()), stop_signal() ? "signal" : "duration_elapsed");
  CycleResult stop;  // zero speeds, input pair (0, 0): "no inputs"
  stop.state = State::kStop;
  for (int i = 0; i < 3; ++i) send(stop, rt::now_ns());
  stats_.stop_sent = true;
  done_.store(true);
}

}  // namespace skid
