// The daemon's logic without sockets or clocks: newest-sample buffers, estimator, controller and
// the safety modes (docs/daemon.md, "Modes"). Time enters as an argument [s, daemon clock], so
// skid-nmpcd, skid-replay and the tests run exactly the same code.
#pragma once
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "app_config/app_config.hpp"
#include "daemon_core/command_shaper.hpp"
#include "daemon_core/core_state.hpp"
#include "daemon_core/trajectory_clock.hpp"
#include "daemon_core/mission.hpp"
#include "daemon_core/operator_request.hpp"
#include "skid/controller.hpp"
#include "skid/enum_names.hpp"
#include "skid/estimator.hpp"
#include "skid/model.hpp"
#include "skid/protocol.hpp"
#include "skid/start_alignment.hpp"
#include "skid/trajectory.hpp"

namespace skid {

struct LoopSnapshot;  // operator_link.hpp

// SafetyParams: src/app_config/app_config.hpp (the "daemon" section holds it).


// The answer to an operator request (docs/operator.md, "Lifecycle").
struct OperatorAck {
  uint64_t id = 0;
  bool accepted = false;
  const char* detail = "";  // static: why refused, or what the command did
  State state = State::kWaitData;  // after the command
};

struct ModeChange {
  double time_s = 0.0;  // daemon clock
  State from = State::kWaitData, to = State::kWaitData;
  const char* reason = "";  // static string
  double trajectory_time_s = 0.0;  // the trajectory clock at the change
  // Age of the newest wheel sample at the decision (its receive time on the daemon clock;
  // NaN before the first one): a STOP's latency from the last datagram (docs/safety.md).
  double wheel_age_s = 0.0;
  // The off-path guard's errors against the reference being tracked (docs/safety.md, "Off-path
  // guard"); NaN for every other reason.
  double path_error_m = std::numeric_limits<double>::quiet_NaN();
  double path_heading_error_rad = std::numeric_limits<double>::quiet_NaN();
};

// One stretch of cycles the start gate refused (docs/safety.md, "Start gate"), from its first
// refusal to the cycle it passed (or a stop request). Plain data: the loop copies the current one
// into its status record, the status side formats it (docs/daemon.md, "Health").
struct GateHold {
  const char* reason = nullptr;  // the latest refusal's: "start_position_error" | "start_heading_error"
  double start_s = 0.0;          // daemon clock: the first refusal
  double end_s = 0.0;            // the latest refusal; once closed, the release or the stop request
  bool open = false;             // the gate is holding
  bool passed = false;           // closed by the gate passing (false: by a stop request)
  long cycles = 0;               // refused cycles
  double position_error_m = 0.0, heading_error_rad = 0.0;  // at the latest refusal
  // The limits compared against; bidirectional has no heading limit (pi: any heading passes).
  double max_position_error_m = 0.0, max_heading_error_rad = 0.0;
  double join_time_s = 0.0;      // the trajectory time compared against
  double held_s() const { return end_s - start_s; }
};

struct CycleResult {
  WheelSpeeds command = WheelSpeeds::Zero();
  State state = State::kWaitData;
  double trajectory_time_s = 0.0;  // reference time of this command (advances only in RUN)
  bool solved = false;             // controller.step or initialise ran this cycle
  bool initialised = false;        // the converged start-up solve ran this cycle
  SolveSummary solve;
  // RUN: the controller's command u*_1 before the core shapes it (floor, box, rate limit).
  WheelSpeeds planned = WheelSpeeds::Zero();
  bool fallback = false;
  bool on_odometry = false;        // RUN while the pose is older than pose_timeout_s
  uint32_t pose_seq = 0, wheel_seq = 0;  // inputs used
  bool mode_changed = false;
  ModeChange change;
  bool wheels_predicted = false;   // RUN on the predicted wheel speeds (newest sample late)
  // RUN with the trajectory clock waiting for a bidirectional turn in place (StartAlignment).
  bool aligning = false;
  // Start gate (docs/safety.md, "Start gate"): set on a cycle where data was ready to start but
  // the measured pose was too far from the reference it would join; the core stays in HOLD/STOP.
  const char* gate_reason = nullptr;  // "start_position_error" | "start_heading_error" | null
  double gate_position_error_m = 0.0, gate_heading_error_rad = 0.0;
  double gate_join_time_s = 0.0;      // the trajectory time the gate compared against
  // The operator request taken this cycle (DaemonCore::take_request): its answer.
  bool acked = false;
  OperatorAck ack;
  // Missions the core let go this cycle (replaced, aborted, a refused start's): the loop hands
  // them back to be freed off the loop: the one replaced or cleared, a refused or withdrawn
  // preemption's, the spare of a Start's two preparations (from rest, for the moving platform).
  std::array<Mission*, 3> retired{};
  // A mission ended this cycle (completed, aborted, preempted, failed).
  bool result_ready = false;
  MissionResult result;
};

// The WHEEL_COMMAND of a cycle, as skid-nmpcd sends it and skid-replay compares it: the state's
// wire mode, the command, the input pair it was computed from and its trajectory time.
protocol::WheelCommandMessage make_command(const CycleResult& r, uint32_t sequence,
                                           uint64_t sender_time_ns);

// Where RUN's command comes from with solver.threading: async (docs/daemon.md, "Solver
// threading"; implemented in solver_thread.hpp). The mode logic, the start gate, the rate limit
// and DECEL / STOP stay in DaemonCore, the same in both modes.
class AsyncPlanner {
 public:
  virtual ~AsyncPlanner() = default;
  // RUN was entered: `controller` holds the converged start-up plan for `in` at now_s.
  virtual void begin(double now_s, const ControllerInput& in, const Controller& controller) = 0;
  // A RUN cycle: hand `in` (the estimate at now_s) to the solver and answer from the newest plan
  // at now_s; fallback = that plan is too old. Never waits, never allocates.
  virtual ControllerOutput command(double now_s, const ControllerInput& in) = 0;
};

struct CoreCounters {
  long cycles = 0;
  long run_cycles = 0;
  long odometry_cycles = 0;
  long fallbacks = 0;
  long non_finite_estimates = 0;
  long init_solves = 0, init_failures = 0;
  long pose_samples = 0, wheel_samples = 0;   // accepted into the newest-sample buffers
  long pose_backlog_dropped = 0, wheel_backlog_dropped = 0;  // superseded before being used
  double max_slip_rad_s = 0.0;               // max |front - rear| on one side
  double slip_sum_rad_s = 0.0;
  long slip_count = 0;
  double init_solve_time_us_max = 0.0;
  long wheel_predicted_cycles = 0;     // RUN cycles on predicted wheel speeds
  long align_wait_cycles = 0;          // RUN cycles the clock waited for the heading (aligning)
  // RUN cycles whose reference window, through the model with the estimated slip, leaves the
  // wheel bounds (ControllerOutput::ff_excess_rad_s > kReferenceExcessRadS), and the worst.
  static constexpr double kReferenceExcessRadS = 0.005;
  long reference_outside_cycles = 0;
  double reference_excess_max_rad_s = 0.0;
  long gate_blocked_cycles = 0;        // cycles held by the start gate
  const char* gate_last_reason = nullptr;  // the latest gate refusal (static string)
  double gate_last_position_error_m = 0.0, gate_last_heading_error_rad = 0.0;
  double gate_held_s = 0.0;            // all closed holds together
  long gate_holds_dropped = 0;         // closed holds beyond the list's reserved capacity
  // Schedule lag (docs/safety.md, "Recovery and the trajectory clock"): daemon time since the
  // first RUN command minus the trajectory time, latest and largest; 0 before the first RUN.
  double schedule_lag_s = 0.0, schedule_lag_max_s = 0.0;
  // Off-path guard (docs/safety.md, "Off-path guard"): the largest errors of the estimate
  // against the reference being tracked over all RUN cycles (the margin to the guard's limits),
  // and the errors at the trip (0 when it never tripped).
  double path_error_max_m = 0.0, path_heading_error_max_rad = 0.0;
  long off_path_trips = 0;
  double off_path_error_m = 0.0, off_path_heading_error_rad = 0.0;
  // Recovery (docs/safety.md, "Recovery and the trajectory clock"): recoveries whose trajectory
  // clock ramped from the platform's speed, the trajectory time the ramps cost (the schedule lag
  // they add), and how far the rejoins moved the trajectory time ahead of the paused point.
  long clock_ramps = 0;
  double clock_ramp_lost_s = 0.0, rejoin_advance_s = 0.0;
};

// The estimator as the summary and STATUS report it (docs/daemon.md, "Summary"): plain data, so
// the loop can copy it into its status record. The estimator restarts at every STOP (a fresh fix
// after a restart), the final STOP at exit included, so the core keeps this record across those
// restarts: the counters add up over the run, the values are those of the newest filter that
// had a pose.
struct EstimatorReport {
  bool has_pose = false;         // some filter had a pose this run (else the values are initial)
  ModelSlip model_slip;          // the slip given to the controller's model (rate-limited)
  ModelSlip filter_slip;         // the filter's slip states (bounded, not rate-limited)
  double pose_std_m = 0.0, heading_std_rad = 0.0;  // from the covariance
  double fix_noise_m = 0.0, fix_noise_rad = 0.0;   // Estimator::fix_noise_std: configured or learnt
  long fixes_used = 0, fixes_rejected = 0, gate_resets = 0;
  long longest_gated_run = 0;       // fixes rejected in a row, the most
  double longest_gated_run_s = 0.0; // the longest the gate kept the filter without a fix
  double odometry_s = 0.0;          // RUN time on odometry alone (CoreCounters::odometry_cycles)
  long restarts = 0;                // filters restarted at a STOP after they had a pose
};

// The daemon section's safety part as the core runs it: the deceleration never above the tighter
// ocp.du bound.
SafetyParams safety_params(const AppConfig& c);

class DaemonCore {
 public:
  // The start-up mission tracks `trajectory` (which must outlive the core); it starts by itself
  // unless set_autostart(false).
  DaemonCore(const PlatformParams& platform, const OcpParams& ocp, const SolverParams& solver,
             const EstimatorParams& estimator, const SafetyParams& safety,
             const Trajectory& trajectory);
  // `startup` may be null: no mission until an operator's Start brings one.
  DaemonCore(const PlatformParams& platform, const OcpParams& ocp, const SolverParams& solver,
             const EstimatorParams& estimator, const SafetyParams& safety,
             std::unique_ptr<Mission> startup);
  ~DaemonCore();
  bool ok(std::string* error) const {
    if (!error_.empty() && error) *error = error_;
    return error_.empty();
  }
  // mission.autostart (docs/operator.md, "Lifecycle"): false, the start-up mission waits in HOLD
  // for an operator's Start. Before the first cycle.
  void set_autostart(bool autostart) { armed_ = autostart && mission_ != nullptr; }
  // An operator request for the next cycle (one per cycle: the loop takes one from the queue
  // when none is pending). Its answer comes in that cycle's CycleResult::ack.
  bool request_pending() const { return pending_request_; }
  void take_request(const OperatorRequest& request) {
    request_ = request;
    pending_request_ = true;
  }

  // Newest-sample buffers: a newer sample replaces an unused older one (counted as backlog).
  // Times on the daemon clock; capture_time_s = receive time minus the sender-reported age.
  void on_pose(double rx_time_s, double capture_time_s, const Pose& pose, uint32_t seq);
  // Wheels FL, FR, RR, RL [rad/s] sampled at t_s.
  void on_wheels(double t_s, const std::array<double, 4>& wheels, uint32_t seq);

  CycleResult cycle(double now_s);
  // solver.threading: async: RUN's commands come from `planner` (outlives the core; null: sync,
  // Controller::step in the cycle). Set before the first cycle.
  void set_async_planner(AsyncPlanner* planner) { async_ = planner; }
  // Emergency stop request (SIGTERM): the next cycles send STOP.
  void request_stop(double now_s, const char* reason);

  State state() const { return mode_.state; }
  const CoreCounters& counters() const { return c_; }
  const std::vector<ModeChange>& mode_changes() const { return changes_; }
  // The start gate's current hold (open) or the latest closed one; the closed holds in order.
  const GateHold& gate_hold() const { return gate_; }
  const std::vector<GateHold>& gate_holds() const { return gate_holds_; }
  // The heading limit of the start gate for the drive direction (docs/safety.md, "Start gate").
  double max_heading_error_rad() const;
  long mode_changes_dropped() const { return changes_dropped_; }
  const Controller& controller() const { return *mission_->controller; }  // when has_mission()
  bool has_mission() const { return mission_ != nullptr; }
  const Mission* mission() const { return mission_.get(); }
  // Why WAIT_DATA or STOP holds the platform: "no mission", "waiting for start", "paused",
  // "aborted", "off_path", "waiting for data", "start gate", "stop requested"; "" when moving.
  const char* hold_reason() const;
  bool paused() const { return latched(Latch::kPaused); }
  // The core's part of the operator interface's snapshot (operator_link.hpp): mode, mission,
  // progress, estimate, reference, plan. No allocation.
  void fill_snapshot(double now_s, LoopSnapshot* s) const;
  // The mission results so far, in order (reserved at construction).
  const std::vector<MissionResult>& results() const { return results_; }
  long results_dropped() const { return results_dropped_; }
  // The live filter: it restarts at every STOP, so its counters start again there.
  const Estimator& estimator() const { return estimator_; }
  // Over the whole run, current at any time, after the final STOP too (EstimatorReport).
  // Allocation-free: the loop copies it into its status records.
  EstimatorReport estimator_report() const;
  double trajectory_time_s() const { return clock_.time_s(); }
  // The newest measured side speeds [right, left] the last cycle took (zero before the first).
  const WheelSpeeds& wheel_speeds() const { return wheels_; }
  bool finished() const { return mode_.state == State::kFinished; }

 private:
  // Every mode change: the new mode with its data (core_state.hpp, Mode) and the record.
  void set_state(double now_s, const Mode& m, CycleResult* r,
                 double path_error_m = std::numeric_limits<double>::quiet_NaN(),
                 double path_heading_error_rad = std::numeric_limits<double>::quiet_NaN());
  bool start_run(double now_s, CycleResult* r, WheelSpeeds* first_cmd);
  // The start gate: true when the measured pose is close enough to the reference at the join
  // time (then traj_t_ is set to it); otherwise fills r's gate fields.
  bool gate_passes(double now_s, CycleResult* r);
  // The trajectory time a start at `pose` joins (the start gate compares against it).
  double join_time_s(const Pose& pose) const;
  // RUN resumes after a recovery: the trajectory clock ramps from the platform's speed.
  void begin_clock_ramp();
  void close_gate_hold(double now_s, bool passed);
  // The off-path guard: true once the estimate has been beyond the path limits for
  // path_error_persist_s in a row (then it latches the stop and enters DECEL).
  bool leaves_path(double now_s, const Pose& pose, bool aligning, CycleResult* r);
  WheelSpeeds floor_at(double t_s) const;
  // The steps of cycle(), in order (core.cpp says what each does).
  struct Freshness {
    double wheel_age_s = 0.0, pose_age_s = 0.0;
    bool wheels_fresh = false;        // within wheel_timeout_s (else STOP)
    bool wheels_late = false;         // older than two periods: RUN on the plan's prediction
    bool wheels_predictable = false;  // within wheel_predict_s (else DECEL)
  };
  double step_time(double now_s, double* since_cmd_s);
  void take_samples();
  Freshness freshness(double now_s) const;
  bool catch_up_clock() const;
  void hold_step(double now_s, const Freshness& f, CycleResult* r, WheelSpeeds* cmd);
  void run_step(double now_s, double dt, const Freshness& f, bool catch_up, CycleResult* r,
                WheelSpeeds* cmd, WheelSpeeds* floor);
  bool run_ends(double now_s, const Freshness& f, const Pose& pose, CycleResult* r);
  void steer(double now_s, const Freshness& f, const Pose& pose, CycleResult* r, WheelSpeeds* cmd,
             WheelSpeeds* floor);
  void decel_step(double now_s, double dt, const Freshness& f, CycleResult* r, WheelSpeeds* cmd);
  void record(double now_s, CycleResult* r);
  // Operator requests (docs/operator.md, "Lifecycle"), taken at the start of a cycle.
  void handle_request(double now_s, CycleResult* r);
  bool moving() const { return mode_.state == State::kRun || mode_.state == State::kDecel; }
  // Swaps `m` in (the old one to r->retired; null: keeps the mission) with the trajectory clock
  // at its start, armed.
  void install_mission(Mission* m, CycleResult* r);
  void reset_run(bool armed);
  // A preemption in RUN without a stop, when the new reference fits (docs/operator.md).
  // False with *why (static: the ack's detail) when the new mission does not fit.
  bool splice(double now_s, const OperatorRequest& q, CycleResult* r, const char** why);
  void retire_mission(CycleResult* r);
  void end_mission(double now_s, const char* outcome, const ShortText& by, const char* detail,
                   CycleResult* r);
  // At STOP after DECEL: what an abort or a preemption left to do.
  void finish_stop(double now_s, CycleResult* r);
  const Trajectory& traj() const { return *mission_->trajectory; }

  bool latched() const { return mode_.latch != Latch::kNone; }
  bool latched(Latch l) const { return mode_.latch == l; }
  // The current mode keeps its state and takes (or drops) a latched stop: a request in DECEL,
  // WAIT_DATA or STOP changes what the mode ends in, not the mode (docs/operator.md).
  void latch(Latch l) { mode_.latch = l; }
  // A pause, an abort or a preemption: RUN decelerates to a STOP latched by it; DECEL,
  // WAIT_DATA and STOP keep their state and take the latch.
  void latch_stop(double now_s, Latch l, CycleResult* r);

  SafetyParams p_;
  OcpParams ocp_;
  CommandShaper shaper_;  // the one place a command is clamped; keeps the last one sent
  TrajectoryClock clock_;
  std::unique_ptr<Mission> mission_;  // null: no mission
  Estimator estimator_;
  Model model_;  // the nominal model: the clock ramp's wheel speeds
  std::string error_;  // why the start-up mission could not be made
  AsyncPlanner* async_ = nullptr;
  Mode mode_;  // the state and its data; changed by set_state (a request may latch a stop)
  // Newest samples not yet moved into the estimator.
  struct PendingPose { bool valid = false; double rx = 0, t = 0; Pose pose = Pose::Zero(); uint32_t seq = 0; };
  struct PendingWheels { bool valid = false; double t = 0; WheelSpeeds w = WheelSpeeds::Zero(); uint32_t seq = 0; };
  PendingPose pending_pose_;
  PendingWheels pending_wheels_;
  bool have_pose_ = false, have_wheels_ = false;
  double pose_rx_s_ = -1e300, wheel_rx_s_ = -1e300;
  uint32_t pose_seq_ = 0, wheel_seq_ = 0;
  WheelSpeeds wheels_ = WheelSpeeds::Zero();
  double last_cycle_s_ = 0.0;
  bool first_cycle_ = true;
  double first_run_s_ = 0.0;  // daemon clock of the first RUN command (schedule lag)
  double fresh_since_s_ = -1.0;
  // This run of the mission has been in RUN (reset with the run, kept across its STOPs): its
  // starts are recoveries (the recovery hold, the rejoin, the schedule lag).
  bool ever_ran_ = false;
  // The next cycle's step takes no trajectory time: the one after a start-up solve, in whatever
  // mode it runs (a splice may decelerate in its own cycle), so it is not RUN's data.
  bool skip_dt_ = false;
  StartAlignment alignment_;  // begun at each start_run
  bool stop_requested_ = false;  // the daemon's end: no start after it, whatever the mode
  double off_path_since_s_ = -1.0;  // first cycle of the current stretch beyond the path limits
  long consecutive_failures_ = 0;
  // The lifecycle (docs/operator.md): armed_ lets WAIT_DATA / STOP start the mission; a Start
  // that preempts a moving mission waits in pending_mission_ for the STOP (owned here: it
  // outlives the DECEL and STOP of the preemption); an Abort's mission (Latch::kAborted) is let
  // go at its STOP.
  bool armed_ = true;
  bool resuming_ = false;        // the next start is a Resume ("resumed")
  Mission* pending_mission_ = nullptr;
  bool spliced_ = false;         // this cycle spliced a mission in while moving
  ShortText stop_by_;            // who paused, aborted or preempted
  bool pending_request_ = false;
  OperatorRequest request_;
  std::vector<MissionResult> results_;  // reserved at construction, never grows past it
  long results_dropped_ = 0;
  CoreCounters c_;
  // Folds the live filter into done_ before it restarts (estimator_report()).
  void retire_estimator();
  EstimatorReport done_;  // counters of the restarted filters, values of the newest one with a pose
  std::vector<ModeChange> changes_;  // reserved at construction, never grows past it
  long changes_dropped_ = 0;
  GateHold gate_;
  std::vector<GateHold> gate_holds_;  // reserved at construction, never grows past it
};

}  // namespace skid
