#include "daemon_core/core.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "skid/ramp.hpp"

namespace skid {

namespace {
bool finite3(const Pose& p) { return std::isfinite(p(0)) && std::isfinite(p(1)) && std::isfinite(p(2)); }
bool finite4(const std::array<double, 4>& w) {
  for (double v : w)
    if (!std::isfinite(v)) return false;
  return true;
}
constexpr double kNever = -1e300;
// The core's records never grow past their reserved capacity (no allocation in the loop): a
// record beyond it is counted instead.
template <typename T>
void keep_or_count(std::vector<T>* records, const T& r, long* dropped) {
  if (records->size() < records->capacity())
    records->push_back(r);
  else
    ++*dropped;
}
// A recovery rejoins within this much path ahead of the paused point: about twice the distance a
// DECEL ramp rolls from u_max (0.8 rad/s at 0.2 rad/s^2, r 0.5 m: 0.8 m), never a later pass of
// the path near the same place (the lemniscate's crossing).
constexpr double kRejoinSearch_m = 2.0;
constexpr double kRampAccelShare = 0.7;
// A splice takes a platform at most this much faster than the new reference where it joins.
constexpr double kSpliceSpeedMargin_mps = 0.05;  // of the wheel acceleration bound: room for the feedback
constexpr double kPi = 3.14159265358979323846;
double wrapped(double a) { return std::remainder(a, 2.0 * kPi); }
}  // namespace

SafetyParams safety_params(const AppConfig& c) {
  SafetyParams s = c.daemon;  // the SafetyParams part of DaemonParams
  const double du = std::min(-c.ocp.du_min.maxCoeff(), c.ocp.du_max.minCoeff());
  if (du > 0.0) s.decel_rad_s2 = std::min(s.decel_rad_s2, du);
  return s;
}

protocol::WheelCommandMessage make_command(const CycleResult& r, uint32_t sequence,
                                           uint64_t sender_time_ns) {
  protocol::WheelCommandMessage m;
  m.sequence = sequence;
  m.sender_time_ns = sender_time_ns;
  m.right_rad_s = r.command(0);
  m.left_rad_s = r.command(1);
  m.mode = wire_mode(r.state);
  m.pose_sequence = r.pose_seq;
  m.wheel_sequence = r.wheel_seq;
  m.trajectory_time_s = r.trajectory_time_s;
  return m;
}

DaemonCore::DaemonCore(const PlatformParams& platform, const OcpParams& ocp,
                       const SolverParams& solver, const EstimatorParams& estimator,
                       const SafetyParams& safety, const Trajectory& trajectory)
    : DaemonCore(platform, ocp, solver, estimator, safety, nullptr) {
  mission_ = make_mission(trajectory.name(), trajectory, platform, ocp, solver, &error_);
  if (!mission_ && error_.empty()) error_ = "the controller could not be made";
  armed_ = mission_ != nullptr;
}

DaemonCore::DaemonCore(const PlatformParams& platform, const OcpParams& ocp,
                       const SolverParams& solver, const EstimatorParams& estimator,
                       const SafetyParams& safety, std::unique_ptr<Mission> startup)
    : p_(safety),
      ocp_(ocp),
      shaper_(ocp, safety.control_rate_hz, safety.decel_rad_s2),
      mission_(std::move(startup)),
      estimator_(platform, estimator),
      model_(platform) {
  (void)solver;
  changes_.reserve(4096);
  gate_holds_.reserve(256);
  results_.reserve(256);
  armed_ = mission_ != nullptr;
}

// A mission still waiting for the STOP of the one it preempts is the core's to free.
DaemonCore::~DaemonCore() { delete pending_mission_; }

// The trajectory time a start joins (docs/safety.md, "Start gate" and "Recovery and the trajectory
// clock"): the first start at the configured join; a recovery on the pause clock at the reference
// point nearest the platform within kRejoinSearch_m of path ahead of where the clock paused
// (never behind it: forward only the platform cannot back up to it) and before the reference
// next comes to rest or reverses (a stop's wait, a K-turn's return leg are never skipped), so a
// platform that rolled on through its DECEL ramp rejoins beside itself; on the catch_up clock
// the schedule's point.
double DaemonCore::join_time_s(const Pose& pose) const {
  const bool rejoin = ever_ran_ && p_.recovery.clock == RecoveryClock::kPause;
  const bool nearest = !ever_ran_ ? p_.start.join == StartJoin::kNearest
                                  : rejoin || p_.start.join == StartJoin::kNearest;
  const JoinTable& join = mission_->join;
  if (!nearest || join.points.empty()) return clock_.time_s();
  const size_t first = ever_ran_ ? static_cast<size_t>(std::ceil(clock_.time_s() / JoinTable::kStep_s)) : 0;
  if (first >= join.points.size()) return clock_.time_s();
  const double arc_limit = rejoin ? join.arc_m[first] + kRejoinSearch_m : 1e300;
  double best = 1e300;
  size_t best_i = first;
  const Eigen::Vector2d p(pose(0), pose(1));
  for (size_t i = first; i < join.points.size() && join.arc_m[i] <= arc_limit; ++i) {
    if (rejoin && i > first && join.motion_ends[i]) break;  // never past a stop or a reversal
    const double d = (join.points[i] - p).squaredNorm();
    if (d < best) { best = d; best_i = i; }
  }
  return std::max(clock_.time_s(), best_i * JoinTable::kStep_s);
}

bool DaemonCore::gate_passes(double now_s, CycleResult* r) {
  const Pose pose = estimator_.estimate(now_s);
  if (!finite3(pose)) return true;  // start_run refuses it and counts it
  const double t_join = join_time_s(pose);
  const Pose ref = traj().sample(t_join).pose;
  const double pos_err = std::hypot(pose(0) - ref(0), pose(1) - ref(1));
  const double head_err = std::abs(wrapped(pose(2) - ref(2)));
  const bool forward_only = ocp_.direction == DriveDirection::kForwardOnly;
  const char* reason = nullptr;
  if (!(pos_err <= p_.start.max_position_error_m)) reason = "start_position_error";
  else if (forward_only && !(head_err <= p_.start.max_heading_error_rad)) reason = "start_heading_error";
  r->gate_position_error_m = pos_err;
  r->gate_heading_error_rad = head_err;
  r->gate_join_time_s = t_join;
  if (reason) {
    r->gate_reason = reason;
    ++c_.gate_blocked_cycles;
    c_.gate_last_reason = reason;
    c_.gate_last_position_error_m = pos_err;
    c_.gate_last_heading_error_rad = head_err;
    if (!gate_.open) {
      gate_ = GateHold{};
      gate_.open = true;
      gate_.start_s = now_s;
    }
    gate_.reason = reason;
    gate_.end_s = now_s;
    ++gate_.cycles;
    gate_.position_error_m = pos_err;
    gate_.heading_error_rad = head_err;
    gate_.max_position_error_m = p_.start.max_position_error_m;
    gate_.max_heading_error_rad = max_heading_error_rad();
    gate_.join_time_s = t_join;
    return false;
  }
  close_gate_hold(now_s, /*passed=*/true);
  if (ever_ran_) c_.rejoin_advance_s += t_join - clock_.time_s();
  clock_.join(t_join);
  return true;
}

bool DaemonCore::leaves_path(double now_s, const Pose& pose, bool aligning, CycleResult* r) {
  if (!finite3(pose)) return false;  // counted towards K consecutive failures instead
  const Pose ref = traj().sample(clock_.time_s()).pose;
  const double pos_err = std::hypot(pose(0) - ref(0), pose(1) - ref(1));
  // While a bidirectional start turns in place the heading is off by design (StartAlignment).
  const double head_err = aligning ? 0.0 : std::abs(wrapped(pose(2) - ref(2)));
  c_.path_error_max_m = std::max(c_.path_error_max_m, pos_err);
  c_.path_heading_error_max_rad = std::max(c_.path_heading_error_max_rad, head_err);
  if (pos_err <= p_.max_path_error_m && head_err <= p_.max_path_heading_error_rad) {
    off_path_since_s_ = -1.0;
    return false;
  }
  if (off_path_since_s_ < 0.0) off_path_since_s_ = now_s;
  if (now_s - off_path_since_s_ < p_.path_error_persist_s) return false;
  ++c_.off_path_trips;
  c_.off_path_error_m = pos_err;
  c_.off_path_heading_error_rad = head_err;
  set_state(now_s, Mode::decel(to_string(Latch::kOffPath), DecelEnd::kStop, Latch::kOffPath), r,
            pos_err, head_err);
  return true;
}

// Forward only, a platform far off the reference heading must loop round to align (metres off
// the path); bidirectional it turns in place, so only the position limit applies
// (docs/drive_direction.md).
double DaemonCore::max_heading_error_rad() const {
  return ocp_.direction == DriveDirection::kForwardOnly ? p_.start.max_heading_error_rad : kPi;
}

void DaemonCore::close_gate_hold(double now_s, bool passed) {
  if (!gate_.open) return;
  gate_.open = false;
  gate_.passed = passed;
  gate_.end_s = now_s;
  c_.gate_held_s += gate_.held_s();
  keep_or_count(&gate_holds_, gate_, &c_.gate_holds_dropped);
}

void DaemonCore::on_pose(double rx_time_s, double capture_time_s, const Pose& pose, uint32_t seq) {
  if (!std::isfinite(capture_time_s) || !finite3(pose)) return;  // the decoder already rejects these
  if (pending_pose_.valid) ++c_.pose_backlog_dropped;
  pending_pose_ = {true, rx_time_s, capture_time_s, pose, seq};
  ++c_.pose_samples;
}

void DaemonCore::on_wheels(double t_s, const std::array<double, 4>& w, uint32_t seq) {
  if (!std::isfinite(t_s) || !finite4(w)) return;
  if (pending_wheels_.valid) ++c_.wheel_backlog_dropped;
  // FL, FR, RR, RL: a side's speed is the mean of its wheels; front/rear disagreement is slip.
  pending_wheels_ = {true, t_s, WheelSpeeds(0.5 * (w[1] + w[2]), 0.5 * (w[0] + w[3])), seq};
  const double slip = std::max(std::abs(w[1] - w[2]), std::abs(w[0] - w[3]));
  c_.max_slip_rad_s = std::max(c_.max_slip_rad_s, slip);
  c_.slip_sum_rad_s += slip;
  ++c_.slip_count;
  ++c_.wheel_samples;
}

void DaemonCore::request_stop(double now_s, const char* reason) {
  CycleResult dummy;
  if (!stop_requested_ && moving()) {
    ShortText by;
    by.set("daemon");
    end_mission(now_s, to_string(Latch::kAborted), by, reason, &dummy);
  }
  stop_requested_ = true;
  close_gate_hold(now_s, /*passed=*/false);  // no gate is evaluated after a stop request
  if (mode_.state != State::kStop && mode_.state != State::kFinished)
    set_state(now_s, Mode::stop(reason, mode_.latch), &dummy);
}

const char* DaemonCore::hold_reason() const {
  if (moving()) return "";
  if (stop_requested_) return "stop requested";
  if (!mission_) return "no mission";
  if (latched()) return to_string(mode_.latch);
  if (mode_.state == State::kFinished) return "mission complete";
  if (!armed_) return "waiting for start";
  if (gate_.open) return "start gate";
  return "waiting for data";
}

// docs/operator.md, "Lifecycle": what each request does in each state. A refused request
// changes nothing (a refused Start's mission goes back to be freed).
void DaemonCore::handle_request(double now_s, CycleResult* r) {
  pending_request_ = false;
  const OperatorRequest& q = request_;
  OperatorAck& a = r->ack;
  r->acked = true;
  a.id = q.id;
  a.accepted = false;
  const auto refuse = [&](const char* why) {
    a.detail = why;
    if (q.mission) r->retired[1] = q.mission;
  };
  bool spliced = false;
  const char* not_spliced = "preempting: the running mission stops first, then the new one starts";
  switch (q.command) {
    case OperatorCommand::kStart:
      if (stop_requested_) refuse("the daemon is stopping");
      else if (!q.mission && !mission_) refuse("no mission loaded");
      else if (pending_mission_) refuse("a preemption is already waiting for its stop");
      else if (moving() && !q.mission) refuse("the mission is already running");
      else if (mode_.state == State::kRun && !latched() &&
               (spliced = splice(now_s, q, r, &not_spliced))) {
        a.accepted = true;
        a.detail = "preempted: the new mission spliced in where the platform is (within the start gate)";
      } else if (moving()) {
        // Preemption: the running mission decelerates to STOP, then the new one starts there
        // through the start gate (finish_stop).
        pending_mission_ = q.mission;
        stop_by_ = q.by;
        latch_stop(now_s, Latch::kPreempted, r);
        a.accepted = true;
        a.detail = not_spliced;
      } else if (latched(Latch::kPaused) && !q.mission) {
        refuse("the mission is paused: Resume it or Abort it");
      } else {
        if (q.mission && mission_ && ever_ran_ && mode_.state != State::kFinished)
          end_mission(now_s, to_string(Latch::kPreempted), q.by, "", r);
        install_mission(q.mission, r);
        set_state(now_s, Mode::wait_data("start"), r);
        a.accepted = true;
        a.detail = "started: RUN once the data are fresh and the start gate passes";
      }
      // Every way but the splice starts from rest: the mission prepared for the moving platform
      // goes back.
      if (!spliced) r->retired[2] = q.moving;
      break;
    case OperatorCommand::kPause:
      if (!mission_ || mode_.state == State::kFinished || (!moving() && !armed_)) refuse("nothing to pause");
      else if (latched(Latch::kPaused)) refuse("already paused");
      else if (latched() || stop_requested_) refuse("the mission is already stopping");
      else {
        stop_by_ = q.by;
        latch_stop(now_s, Latch::kPaused, r);
        a.accepted = true;
        a.detail = "pausing: DECEL to STOP, the trajectory clock waits";
      }
      break;
    case OperatorCommand::kResume:
      if (!latched(Latch::kPaused)) refuse("not paused");
      else {
        latch(Latch::kNone);
        resuming_ = ever_ran_;
        a.accepted = true;
        a.detail = "resuming: RUN again through the start gate";
      }
      break;
    case OperatorCommand::kAbort:
      if (!mission_) {
        refuse("no mission");
        break;
      }
      stop_by_ = q.by;
      if (pending_mission_) {
        r->retired[1] = pending_mission_;
        pending_mission_ = nullptr;
      }
      a.accepted = true;
      if (moving()) {
        latch_stop(now_s, Latch::kAborted, r);
        a.detail = "aborting: DECEL to STOP, then the mission is cleared";
      } else {
        if (mode_.state != State::kFinished) end_mission(now_s, to_string(Latch::kAborted), q.by, "", r);
        retire_mission(r);
        a.detail = "aborted: the mission is cleared";
      }
      break;
  }
  a.state = mode_.state;
}

// docs/operator.md, "Lifecycle": a DECEL that takes a latch ends in STOP (a pause in the final
// DECEL still completes the mission: decel_step).
void DaemonCore::latch_stop(double now_s, Latch l, CycleResult* r) {
  if (mode_.state == State::kRun)
    set_state(now_s, Mode::decel(to_string(l), DecelEnd::kStop, l), r);
  else
    latch(l);
}

// A preemption in RUN whose new reference is within the start gate of the platform where the
// configured join puts it (its beginning, or its nearest point): the new mission takes over in
// this cycle without stopping, from a converged start-up solve at the platform's state; the
// clock ramps from the platform's speed (begin_clock_ramp). Otherwise (false) nothing changed
// and the preemption stops first.
bool DaemonCore::splice(double now_s, const OperatorRequest& q, CycleResult* r,
                        const char** why) {
  const Pose pose = estimator_.estimate(now_s);
  if (!finite3(pose)) {
    *why = "preempting (not spliced: no estimate): the running mission stops first, then the new one starts";
    return false;
  }
  // The mission prepared from the platform's speed when there is one (a reference that starts
  // at speed then starts at this speed, not from rest).
  Mission* next = q.moving ? q.moving : q.mission;
  double t_join = 0.0;
  if (p_.start.join == StartJoin::kNearest && !next->join.points.empty()) {
    const Eigen::Vector2d p(pose(0), pose(1));
    double best = 1e300;
    for (size_t i = 0; i < next->join.points.size(); ++i) {
      const double d = (next->join.points[i] - p).squaredNorm();
      if (d < best) { best = d; t_join = i * JoinTable::kStep_s; }
    }
  }
  const ReferenceSample ref_at = next->trajectory->sample(t_join);
  const Pose& ref = ref_at.pose;
  if (!(std::hypot(pose(0) - ref(0), pose(1) - ref(1)) <= p_.start.max_position_error_m) ||
      !(std::abs(wrapped(pose(2) - ref(2))) <= max_heading_error_rad())) {
    *why = "preempting (not spliced: the new reference is outside the start gate where it joins): "
           "the running mission stops first, then the new one starts";
    return false;
  }
  // Not faster than the new reference there: a slower platform catches up through the clock
  // ramp, a faster one would run past a reference that starts slower (from rest, say) and, forward
  // only, could not come back to it.
  // The reference's speed one period after the join: a sample at a trajectory's very start holds
  // it at rest, also for one that starts at speed.
  const double v_mps = wheels_.allFinite() ? std::abs(model_.twist(wheels_)(0)) : 1e300;
  const double v_ref_mps = next->trajectory->sample(t_join + 1.0 / p_.control_rate_hz).speed_mps;
  if (!(v_mps <= std::abs(v_ref_mps) + kSpliceSpeedMargin_mps)) {
    *why = "preempting (not spliced: the platform is faster than the new reference where it "
           "joins): the running mission stops first, then the new one starts";
    return false;
  }
  end_mission(now_s, to_string(Latch::kPreempted), q.by, "spliced", r);
  if (q.moving) r->retired[2] = q.mission;
  install_mission(next, r);
  clock_.join(t_join);
  spliced_ = true;  // the cycle's command is rate-limited from the last one sent (moving)
  WheelSpeeds first = shaper_.last();
  if (!start_run(now_s, r, &first)) {
    // The new mission's start-up solve failed: stop, and start it again from rest.
    set_state(now_s, Mode::decel("splice_failed", DecelEnd::kStop), r);
  }
  return true;
}

void DaemonCore::install_mission(Mission* m, CycleResult* r) {
  if (m) {
    if (mission_) r->retired[0] = mission_.release();
    mission_.reset(m);
  }
  reset_run(/*armed=*/true);
}

void DaemonCore::retire_mission(CycleResult* r) {
  r->retired[0] = mission_.release();
  reset_run(/*armed=*/false);
}

// The trajectory clock and everything tied to one run of a mission start again.
void DaemonCore::reset_run(bool armed) {
  clock_.reset();
  ever_ran_ = false;
  first_run_s_ = 0.0;
  off_path_since_s_ = -1.0;
  fresh_since_s_ = -1.0;
  consecutive_failures_ = 0;
  resuming_ = false;
  latch(Latch::kNone);
  c_.schedule_lag_s = 0.0;
  armed_ = armed;
}

void DaemonCore::end_mission(double now_s, const char* outcome, const ShortText& by,
                             const char* detail, CycleResult* r) {
  if (!mission_) return;
  MissionResult m;
  m.mission_id.set(mission_->id.c_str());
  m.outcome = outcome;
  m.by = by;
  m.detail = detail;
  m.time_s = now_s;
  keep_or_count(&results_, m, &results_dropped_);
  r->result_ready = true;
  r->result = m;
}

void DaemonCore::finish_stop(double now_s, CycleResult* r) {
  if (latched(Latch::kAborted)) {
    end_mission(now_s, to_string(Latch::kAborted), stop_by_, "", r);
    retire_mission(r);
  } else if (pending_mission_ && latched(Latch::kPreempted)) {
    Mission* next = pending_mission_;
    pending_mission_ = nullptr;
    end_mission(now_s, to_string(Latch::kPreempted), stop_by_, "", r);
    install_mission(next, r);
    set_state(now_s, Mode::wait_data("start"), r);
  }
}

// A mode change to the state it is in changes nothing (neither the state's data nor the record).
void DaemonCore::set_state(double now_s, const Mode& next, CycleResult* r, double path_error_m,
                           double path_heading_error_rad) {
  if (next.state == mode_.state) return;
  ModeChange m{now_s,   mode_.state, next.state, next.reason, clock_.time_s(),
               have_wheels_ ? now_s - wheel_rx_s_ : std::numeric_limits<double>::quiet_NaN(),
               path_error_m, path_heading_error_rad};
  keep_or_count(&changes_, m, &changes_dropped_);
  r->mode_changed = true;
  r->change = m;
  mode_ = next;
  if (next.state == State::kStop) {
    // Whatever comes back (maybe a restarted simulator) starts from a fresh fix.
    retire_estimator();
    estimator_.reset();
    have_pose_ = false;
    pose_rx_s_ = kNever;
    fresh_since_s_ = -1.0;
  }
}

void DaemonCore::retire_estimator() {
  const EstimatorReport live = estimator_report();
  done_ = live;
  // The counters of the live filter are in `live` now; the next filter adds its own to them.
  if (estimator_.has_pose()) ++done_.restarts;
}

EstimatorReport DaemonCore::estimator_report() const {
  EstimatorReport r = done_;
  const Estimator& e = estimator_;
  r.fixes_used += e.fixes_used();
  r.fixes_rejected += e.fixes_rejected();
  r.gate_resets += e.gate_resets();
  r.longest_gated_run = std::max(r.longest_gated_run, e.longest_gated_run());
  r.longest_gated_run_s = std::max(r.longest_gated_run_s, e.longest_gated_run_s());
  r.odometry_s = static_cast<double>(c_.odometry_cycles) / p_.control_rate_hz;
  // The values of the live filter once it has a pose; before any filter had one, the initial
  // values it holds; in between (after a restart) those of the filter before.
  if (e.has_pose() || !done_.has_pose) {
    r.has_pose = e.has_pose();
    r.model_slip = e.model_slip();
    r.filter_slip = e.filter_slip();
    r.pose_std_m = std::sqrt(e.covariance()(0, 0) + e.covariance()(1, 1));
    r.heading_std_rad = std::sqrt(e.covariance()(2, 2));
    r.fix_noise_m = e.fix_noise_std()[0];
    r.fix_noise_rad = e.fix_noise_std()[1];
  }
  return r;
}

// The lower wheel bound of the command at trajectory time t: that of the plan's stage 1, one
// stage later (WheelFloor, skid/wheel_floor.hpp).
WheelSpeeds DaemonCore::floor_at(double t_s) const {
  return mission_->controller->wheel_floor().at(t_s + ocp_.stage_dt_s);
}

// A start that joins a moving reference (a first start with join: nearest in mid-trajectory, a
// recovery on the pause clock) puts the reference beside the platform, but at its own speed while
// the platform is at rest or slowed (docs/safety.md, "Recovery and the trajectory clock"): the
// clock itself ramps, from the platform's measured speed as a share of the reference's to 1 at
// kRampAccelShare of the wheel acceleration bound, as the prepared ends of a reference do
// (skid/feasibility.hpp, ramp_moving_ends). A recovery on the catch_up clock keeps its schedule.
void DaemonCore::begin_clock_ramp() {
  clock_.ramp_from(1.0, 0.0);
  if (ever_ran_ && p_.recovery.clock != RecoveryClock::kPause) return;
  const ReferenceSample ref = traj().sample(clock_.time_s());
  if (!(std::abs(ref.speed_mps) > 0.01)) return;  // at rest or nearly: nothing to ramp
  const WheelSpeeds u = model_.wheel_speeds(ref.speed_mps, ref.yaw_rate_radps);
  const double k = time_map_rate_per_s(ref, model_, ocp_, kRampAccelShare);
  const double v = wheels_.allFinite() ? model_.twist(wheels_)(0) : 0.0;
  double rate = std::clamp(v / ref.speed_mps, 0.0, 1.0);
  // Forward only the wheels never go below u_min: the ramp starts where the slower wheel of the
  // reference's turn is at u_min (the creep speed of skid/feasibility.hpp), or the platform runs
  // ahead of a reference that is slower than it can drive.
  if (ocp_.direction == DriveDirection::kForwardOnly && u.minCoeff() > 0.0)
    rate = std::max(rate, std::min(1.0, (ocp_.u_min.array() / u.array()).maxCoeff()));
  const double rate_per_s = std::isfinite(k) ? k : 0.0;
  if (rate_per_s <= 0.0 || rate >= 1.0) return;
  clock_.ramp_from(rate, rate_per_s);
  ++c_.clock_ramps;
  c_.clock_ramp_lost_s += (1.0 - rate) * (1.0 - rate) / (2.0 * rate_per_s);
}

bool DaemonCore::start_run(double now_s, CycleResult* r, WheelSpeeds* first_cmd) {
  ControllerInput in;
  in.time_s = clock_.time_s();
  in.pose = estimator_.estimate(now_s);
  in.slip = estimator_.model_slip();
  in.wheel_speeds = wheels_;
  if (!mission_) return false;
  if (!finite3(in.pose)) {
    ++c_.non_finite_estimates;
    return false;
  }
  const SolveSummary s = mission_->controller->initialise(in);
  ++c_.init_solves;
  c_.init_solve_time_us_max = std::max(c_.init_solve_time_us_max, s.solve_time_us);
  r->initialised = true;
  r->solved = true;
  r->solve = s;
  if (!s.usable()) {
    ++c_.init_failures;
    fresh_since_s_ = now_s;  // retry after another hold period
    return false;
  }
  set_state(now_s, Mode::run(!ever_ran_ ? "started" : resuming_ ? "resumed" : "recovered"), r);
  resuming_ = false;
  off_path_since_s_ = -1.0;
  begin_clock_ramp();
  alignment_.begin(ocp_);
  if (async_) async_->begin(now_s, in, *mission_->controller);
  // The first command moves from the measured wheel speeds towards the converged plan's u_1
  // within one period's rate bound, and never below the lower wheel bound (u_min forward only,
  // -u_max bidirectional: OcpParams::u_lower; docs/safety.md, "Rate limit").
  const Plan& plan = mission_->controller->fallback_plan();
  const WheelSpeeds target = plan.u.size() > 1 ? plan.u[1] : plan.u[0];
  // Without a measurement from rest: projected, that is u_min forward only, 0 bidirectional.
  // A recovery during a stop at rest (docs/velocity.md) starts from the released floor, not
  // from u_min: the reference is at rest there.
  const WheelSpeeds u_lo = ever_ran_ ? floor_at(clock_.time_s()) : ocp_.u_lower();
  *first_cmd = shaper_.first_command(target, wheels_, u_lo);
  // The slow start-up solve does not eat trajectory time, except on the catch_up clock after a
  // recovery: there the schedule runs on through everything (docs/safety.md).
  skip_dt_ = !(ever_ran_ && p_.recovery.clock == RecoveryClock::kCatchUp);
  if (!ever_ran_) first_run_s_ = now_s;
  ever_ran_ = true;
  consecutive_failures_ = 0;
  return true;
}

// One control cycle (docs/architecture.md, "One control cycle"): the operator's request, the
// newest samples into the estimator, the state's step (which may change the mode), the command
// shaped for the wire, the record.
CycleResult DaemonCore::cycle(double now_s) {
  CycleResult r;
  double dt_since_cmd_s = 0.0;
  const double dt = step_time(now_s, &dt_since_cmd_s);
  ++c_.cycles;
  if (pending_request_) handle_request(now_s, &r);
  take_samples();
  const Freshness f = freshness(now_s);
  const bool catch_up = catch_up_clock();
  if (catch_up && mission_) clock_.keep_schedule(dt, traj().duration_s());
  WheelSpeeds cmd = WheelSpeeds::Zero();
  // The RUN clamp's lower bound: u_lower, or the controller's where the reference comes to rest.
  WheelSpeeds floor = ocp_.u_lower();
  switch (mode_.state) {
    case State::kWaitData:
    case State::kStop: hold_step(now_s, f, &r, &cmd); break;
    case State::kRun: run_step(now_s, dt, f, catch_up, &r, &cmd, &floor); break;
    case State::kDecel: decel_step(now_s, dt, f, &r, &cmd); break;
    case State::kFinished: break;
  }
  r.command = shaper_.shape(mode_.state, cmd, floor, !r.initialised || spliced_, dt_since_cmd_s);
  spliced_ = false;
  record(now_s, &r);
  return r;
}

// The time since the last cycle, within [0, 1] s (a stalled process catches up with real time),
// and *since_cmd_s the same for the rate limit. The cycle after a start-up solve gets 0: the
// slow solve does not eat trajectory time, except on the catch_up clock after a recovery (there
// the schedule runs on through everything; docs/safety.md).
double DaemonCore::step_time(double now_s, double* since_cmd_s) {
  double dt = first_cycle_ ? 1.0 / p_.control_rate_hz : now_s - last_cycle_s_;
  dt = std::clamp(dt, 0.0, 1.0);
  *since_cmd_s = dt;
  if (skip_dt_) {
    dt = 0.0;
    skip_dt_ = false;
  }
  first_cycle_ = false;
  last_cycle_s_ = now_s;
  return dt;
}

// The newest samples from the buffers into the estimator.
void DaemonCore::take_samples() {
  if (pending_wheels_.valid) {
    estimator_.add_wheel_speeds(pending_wheels_.t, pending_wheels_.w);
    wheels_ = pending_wheels_.w;
    wheel_rx_s_ = pending_wheels_.t;
    wheel_seq_ = pending_wheels_.seq;
    have_wheels_ = true;
    pending_wheels_.valid = false;
  }
  if (pending_pose_.valid) {
    if (estimator_.add_pose(pending_pose_.t, pending_pose_.pose)) {
      pose_rx_s_ = pending_pose_.rx;
      pose_seq_ = pending_pose_.seq;
      have_pose_ = true;
    }
    pending_pose_.valid = false;
  }
}

// Graded reaction (docs/safety.md, "Late wheel speeds"): a sample older than two periods is
// replaced by the plan's prediction (the low-level loop tracks the last command) up to
// wheel_predict_s; DECEL after that; STOP after wheel_timeout_s.
DaemonCore::Freshness DaemonCore::freshness(double now_s) const {
  Freshness f;
  f.wheel_age_s = have_wheels_ ? now_s - wheel_rx_s_ : 1e300;
  f.pose_age_s = have_pose_ ? now_s - pose_rx_s_ : 1e300;
  f.wheels_fresh = f.wheel_age_s <= p_.wheel_timeout_s;
  f.wheels_late = f.wheel_age_s > 2.0 / p_.control_rate_hz;
  f.wheels_predictable = f.wheel_age_s <= std::min(p_.wheel_predict_s, p_.wheel_timeout_s);
  return f;
}

// The trajectory clock (docs/safety.md, "Recovery and the trajectory clock"): it advances in
// RUN; on the catch_up clock also in DECEL and STOP once RUN has begun (the schedule keeps
// going, so the recovery's start gate sees the reference where it is by now). Neither clock runs
// while a bidirectional start turns in place (StartAlignment).
bool DaemonCore::catch_up_clock() const {
  return p_.recovery.clock == RecoveryClock::kCatchUp && ever_ran_ &&
         mode_.state != State::kFinished && !alignment_.waiting();
}

// WAIT_DATA and STOP: RUN once both streams are fresh (for recovery_hold_s after a fault), the
// mission is armed and the start gate passes.
void DaemonCore::hold_step(double now_s, const Freshness& f, CycleResult* r, WheelSpeeds* cmd) {
  if (mode_.state == State::kStop) finish_stop(now_s, r);
  if (r->mode_changed) return;  // one mode change per cycle from a request: each one is seen
  if (!mission_ || !armed_) {
    fresh_since_s_ = -1.0;  // the recovery hold counts from the start
    return;
  }
  if (stop_requested_ || latched()) return;
  if (f.wheels_fresh && f.pose_age_s <= p_.pose_timeout_s && estimator_.has_pose()) {
    if (fresh_since_s_ < 0.0) fresh_since_s_ = now_s;
    const double hold = ever_ran_ ? p_.recovery_hold_s : 0.0;
    if (now_s - fresh_since_s_ >= hold && gate_passes(now_s, r)) start_run(now_s, r, cmd);
  } else {
    fresh_since_s_ = -1.0;
  }
}

// RUN: the guards that end it (wheel speeds lost or late, the trajectory's end, the pose lost,
// off the path), the clock, then the controller's command; K failed solves in a row decelerate.
void DaemonCore::run_step(double now_s, double dt, const Freshness& f, bool catch_up,
                          CycleResult* r, WheelSpeeds* cmd, WheelSpeeds* floor) {
  if (!f.wheels_fresh) {
    set_state(now_s, Mode::stop("wheel_speeds_timeout", Latch::kNone), r);
    return;
  }
  if (!f.wheels_predictable && f.wheels_late) {
    set_state(now_s, Mode::decel("wheel_speeds_late", DecelEnd::kRun), r);
    *cmd = shaper_.ramp_down(dt);
    return;
  }
  const Pose pose = estimator_.estimate(now_s);
  r->aligning = alignment_.waiting() && alignment_.wait(pose(2), traj().sample(clock_.time_s()).pose(2));
  if (r->aligning) {
    ++c_.align_wait_cycles;
  } else if (!catch_up) {
    clock_.advance(dt);
  }
  if (run_ends(now_s, f, pose, r)) {
    *cmd = shaper_.ramp_down(dt);
    return;
  }
  steer(now_s, f, pose, r, cmd, floor);
  if (consecutive_failures_ >= p_.max_consecutive_failures) {
    set_state(now_s, Mode::decel("consecutive_failures", DecelEnd::kStop), r);
    *cmd = shaper_.ramp_down(dt);
  }
}

// RUN's guards after the clock: true when one entered DECEL.
bool DaemonCore::run_ends(double now_s, const Freshness& f, const Pose& pose, CycleResult* r) {
  if (clock_.time_s() >= traj().duration_s()) {
    set_state(now_s, Mode::decel("end_of_trajectory", DecelEnd::kFinished), r);
    return true;
  }
  if (f.pose_age_s > p_.pose_timeout_s + p_.odometry_limit_s) {
    set_state(now_s, Mode::decel("pose_timeout", DecelEnd::kStop), r);
    return true;
  }
  return leaves_path(now_s, pose, r->aligning, r);
}

// The controller's command for this cycle (the solver thread's with solver.threading: async),
// the floor it may not go below, and the failure count.
void DaemonCore::steer(double now_s, const Freshness& f, const Pose& pose, CycleResult* r,
                       WheelSpeeds* cmd, WheelSpeeds* floor) {
  ++c_.run_cycles;
  r->on_odometry = f.pose_age_s > p_.pose_timeout_s;
  if (r->on_odometry) ++c_.odometry_cycles;
  ControllerInput in;
  in.time_s = clock_.time_s();
  in.clock = clock_.rate();
  in.pose = pose;
  in.slip = estimator_.model_slip();
  in.wheel_speeds = wheels_;
  if (f.wheels_late) {
    in.wheel_speeds = shaper_.last();
    r->wheels_predicted = true;
    ++c_.wheel_predicted_cycles;
  }
  // A non-finite estimate still goes to the controller: the solver refuses it (kNonFinite)
  // and the controller answers from its shifted fallback plan, which counts towards K.
  if (!finite3(in.pose)) ++c_.non_finite_estimates;
  const ControllerOutput out = async_ ? async_->command(now_s, in) : mission_->controller->step(in);
  r->solved = true;
  r->solve = out.solve;
  r->fallback = out.fallback || !finite3(in.pose);
  if (out.ff_excess_rad_s > CoreCounters::kReferenceExcessRadS) ++c_.reference_outside_cycles;
  c_.reference_excess_max_rad_s = std::max(c_.reference_excess_max_rad_s, out.ff_excess_rad_s);
  *cmd = out.command;
  r->planned = out.command;
  // The controller's floor for its command, and never below the floor of the stage the
  // command belongs to at this trajectory time: the clamp stays a guard of its own.
  *floor = ocp_.stage_lower(out.command_floor).cwiseMax(floor_at(clock_.time_s()));
  if (!std::isfinite((*cmd)(0)) || !std::isfinite((*cmd)(1))) *cmd = shaper_.last();  // never sent
  if (r->fallback) {
    ++c_.fallbacks;
    ++consecutive_failures_;
  } else {
    consecutive_failures_ = 0;
  }
}

// DECEL: the ramp to rest at decel_rad_s2; back to RUN when it was only for late wheel speeds
// and they are current again (rate-limited from the ramp's speed; the plan and the pose never
// stopped); at rest, FINISHED after the trajectory's end, otherwise STOP.
void DaemonCore::decel_step(double now_s, double dt, const Freshness& f, CycleResult* r,
                            WheelSpeeds* cmd) {
  if (!f.wheels_fresh) {
    set_state(now_s, Mode::stop("wheel_speeds_timeout", mode_.latch), r);
    return;
  }
  *cmd = shaper_.ramp_down(dt);
  if (mode_.decel_end == DecelEnd::kRun && !f.wheels_late && !latched()) {
    set_state(now_s, Mode::run("wheel_speeds_resumed"), r);
    off_path_since_s_ = -1.0;  // persistence counts RUN time only
    begin_clock_ramp();
    return;
  }
  if ((*cmd)(0) != 0.0 || (*cmd)(1) != 0.0) return;
  ShortText daemon;
  daemon.set("daemon");
  if (mode_.decel_end == DecelEnd::kFinished && !latched(Latch::kAborted) && !pending_mission_) {
    // A pause in the final DECEL lets the mission complete: the latch ends with the mode.
    set_state(now_s, Mode::finished("trajectory_complete"), r);
    end_mission(now_s, "completed", daemon, "", r);
    armed_ = false;
  } else {
    const Latch l = mode_.latch;
    set_state(now_s, Mode::stop(l != Latch::kNone ? to_string(l) : "decelerated", l), r);
    if (l == Latch::kOffPath) end_mission(now_s, "failed", daemon, to_string(l), r);
  }
}

void DaemonCore::record(double now_s, CycleResult* r) {
  r->state = mode_.state;
  r->trajectory_time_s = clock_.time_s();
  if (ever_ran_ && mode_.state != State::kFinished) {
    c_.schedule_lag_s = (now_s - first_run_s_) - clock_.time_s();
    c_.schedule_lag_max_s = std::max(c_.schedule_lag_max_s, c_.schedule_lag_s);
  }
  r->pose_seq = pose_seq_;
  r->wheel_seq = wheel_seq_;
}

}  // namespace skid
