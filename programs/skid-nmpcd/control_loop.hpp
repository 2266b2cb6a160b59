// The real-time loop of skid-nmpcd (docs/daemon.md, "The real-time loop"): one thread, absolute
// deadlines; each cycle drains both input sockets into the intake, runs DaemonCore::cycle and
// sends one WHEEL_COMMAND. Cycle and phase times go into preallocated histograms; mode changes
// and a periodic status record go as plain data through a lock-free queue to the status side
// (status.hpp). Nothing in the loop logs, blocks or allocates.
#pragma once
#include <atomic>
#include <boost/asio/ip/udp.hpp>
#include <cstdint>
#include <string>

#include "daemon_core/core.hpp"
#include "skid-nmpcd/operator_link.hpp"
#include "runtime/daemon_io.hpp"
#include "runtime/rt.hpp"
#include "skid-nmpcd/solver_thread.hpp"
#include "skid/config.hpp"
#include "skid/metrics.hpp"
#include "skid/trajectory.hpp"
#include "runtime/spsc_queue.hpp"
#include "runtime/udp.hpp"

namespace skid {

enum class EventKind { kModeChange, kStatus, kInitSolve, kSendFault, kStall, kMissionResult, kOperator };
// Plain data only: pushed by the real-time loop, so no strings.
struct Event {
  EventKind kind = EventKind::kStatus;
  double time_s = 0.0;
  State from = State::kWaitData, to = State::kWaitData;
  const char* reason = "";
  long cycles = 0, overruns = 0, fallbacks = 0;
  uint64_t pose_rejected = 0, wheel_rejected = 0;
  uint64_t bad_auth = 0;  // of the rejected: wrong or missing tag (docs/protocol.md)
  long foreign = 0;
  double cycle_p99_us = 0.0, solve_us = 0.0;
  int iterations = 0;
  bool usable = false;
  double traj_t_s = 0.0;
  long send_errors = 0;      // failed command sends so far
  int send_errno = 0;        // errno of the newest failed send
  bool send_fault = false;   // max_send_failures in a row happened (latched)
  double error_m = 0.0;      // tracking error (position) of the newest cycle
  // kModeChange: the off-path guard's errors at the trip (NaN for other reasons).
  double path_error_m = 0.0, path_heading_error_rad = 0.0;
  double stall_s = 0.0;      // kStall: time between the two cycle starts
  GateHold gate;             // kStatus: the start gate's current (open) or latest hold
  EstimatorReport estimator; // kStatus: the estimator over the run (DaemonCore::estimator_report)
  MissionResult result;      // kMissionResult
  // kOperator: a request the loop took, and its answer.
  OperatorCommand command = OperatorCommand::kStart;
  ShortText by;
  OperatorAck ack;
};
using EventQueue = SpscQueue<Event, 1024>;

struct LoopStats {
  explicit LoopStats(int max_us)
      : cycle(max_us), receive(max_us), logic(max_us), solve(max_us), send(max_us),
        outside_solver(max_us), wake_latency(max_us) {}
  LatencyHistogram cycle, receive, logic, solve, send, outside_solver, wake_latency;
  long cycles = 0;  // timed cycles (start-up solves excluded)
  long init_cycles = 0;
  double init_solve_us_max = 0.0;
  long commands_sent = 0, send_errors = 0;
  long send_failures_in_row = 0, max_send_failures_in_row = 0;
  bool send_fault = false;  // daemon.max_send_failures in a row: latched until restart
  // Cycles that started more than wheel_timeout_s after the previous one (the process was not
  // scheduled: SIGSTOP, a VM pause, a higher-priority hog) and the longest gap.
  long stalls = 0;
  double stall_max_s = 0.0;
  long cycles_over_1ms = 0;
  bool stop_sent = false;
};

// The two input sockets (bound) and where the commands go.
struct LoopSockets {
  UdpEndpoint* pose = nullptr;
  UdpEndpoint* wheel = nullptr;
  boost::asio::ip::udp::endpoint command;
};

class ControlLoop {
 public:
  // The daemon clock starts now (mode-change times are seconds after start_ns()).
  // `trajectory` (optional) gives the tracking error of the status records.
  // `async` (solver.threading: async; null: sync): run() starts its solver thread after the
  // loop's own real-time settings and stops it after the loop; `core` takes its commands from it.
  // `link` (optional): the operator interface's hand-over (operator_link.hpp): one request per
  // cycle taken before the core's cycle, its answer, the missions let go and a snapshot every
  // kSnapshotEvery cycles given back.
  ControlLoop(const DaemonParams& d, DaemonCore* core, PacketIntake* intake, const LoopSockets& io,
              OperatorLink* link = nullptr, AsyncSolver* async = nullptr);
  static constexpr long kSnapshotEvery = 10;
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  // The loop thread: daemon.realtime (best effort), then cycles until stop_signal() or, when
  // duration_s > 0, until that much time has passed; then STOP three times (UDP may drop one).
  void run(double duration_s);

  // For the status side, from another thread.
  EventQueue& events() { return events_; }
  const EventQueue& events() const { return events_; }
  long heartbeat() const { return heartbeat_.load(std::memory_order_relaxed); }
  // daemon.max_send_failures commands in a row could not be sent: the watchdog must not be pinged.
  bool send_fault() const { return send_fault_.load(std::memory_order_relaxed); }
  bool done() const { return done_.load(); }
  // The real-time settings' failures (empty: all applied); nullptr until they were applied.
  const std::string* rt_messages() const {
    return rt_applied_.load(std::memory_order_acquire) ? &rt_messages_ : nullptr;
  }

  // After done().
  const LoopStats& stats() const { return stats_; }
  const AsyncSolver* async() const { return async_; }
  long missions_unreturned() const { return missions_unreturned_; }
  long solver_overruns() const { return solver_overruns_; }
  const rt::PeriodicTimer& timer() const { return timer_; }
  int64_t start_ns() const { return start_ns_; }
  double daemon_s(int64_t ns) const { return rt::ns_to_s(ns - start_ns_); }

 private:
  void send(const CycleResult& r, int64_t now_ns);
  void note_stall(int64_t t0);
  void record_times(const CycleResult& r, int64_t deadline, int64_t t0, int64_t t1, int64_t t2,
                    int64_t t3);
  void push_events(const CycleResult& r, int64_t t2, int64_t t3);
  // The operator link's side of a cycle: the request's answer, missions let go, the snapshot.
  void answer_operator(const CycleResult& r, int64_t t3);

  const DaemonParams& d_;
  DaemonCore* core_;
  PacketIntake* intake_;
  LoopSockets io_;
  OperatorLink* link_;
  AsyncSolver* async_;
  long missions_unreturned_ = 0;
  long snapshot_sequence_ = 0;
  double cycle_p99_us_ = 0.0;  // at the latest status record  // retired missions the full queue could not take (leaked)
  long solver_overruns_ = 0;
  const int64_t start_ns_;
  rt::PeriodicTimer timer_;
  LoopStats stats_;
  EventQueue events_;
  std::atomic<bool> done_{false};
  std::atomic<long> heartbeat_{0};
  std::atomic<bool> send_fault_{false};
  std::string rt_messages_;
  std::atomic<bool> rt_applied_{false};
  uint8_t out_[protocol::kMaxMessageSize] = {};
  uint32_t command_seq_ = 0;
  int64_t last_cycle_start_ns_ = 0;
  int64_t status_every_ns_ = 0, next_status_ns_ = 0;
};

}  // namespace skid
