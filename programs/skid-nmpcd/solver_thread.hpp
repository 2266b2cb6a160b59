// solver.threading: async (docs/daemon.md, "Solver threading"). The solver runs in a thread of
// its own; the 1 kHz command cycle never waits for it. Three triple buffers (skid/
// triple_buffer.hpp) carry everything between the two, without locks or allocation:
//   command cycle -> solver: the newest estimate (SolverRequest), each RUN cycle, and the
//                            converged start-up plan (StartPlan) at each start / recovery;
//   solver -> command cycle: the newest plan as a time-stamped command sequence (PlanMessage).
// AsyncCommandSide is the command cycle's half (DaemonCore's AsyncPlanner), SolverWorker the
// solver's half with time as an argument (tests step it by hand), SolverThread runs the worker
// on a thread with its own real-time settings.
#pragma once
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "daemon_core/core.hpp"
#include "runtime/rt.hpp"
#include "skid/controller.hpp"
#include "skid/metrics.hpp"
#include "skid/solver.hpp"
#include "skid/triple_buffer.hpp"

namespace skid {

struct SolverRequest {
  uint64_t seq = 0;    // 0: none yet; one per RUN cycle
  uint64_t epoch = 0;  // starts so far: a new one makes the solver adopt that StartPlan
  double time_s = 0.0; // daemon clock of the estimate
  ControllerInput in;  // trajectory time, estimated pose and wheel speeds at time_s
};

struct StartPlan {
  uint64_t epoch = 0;
  double time_s = 0.0;       // daemon clock of the start-up solve's estimate
  double traj_time_s = 0.0;  // its trajectory time
  Plan plan;                 // sized at construction (copies do not allocate)
};

struct PlanMessage {
  uint64_t epoch = 0, request_seq = 0;
  // Estimate time of the newest accepted solve: the plan's age is measured from it (after a
  // failed solve the plan is the previous one, shifted, and keeps that time).
  double estimate_time_s = 0.0;
  bool usable = false;     // the newest solve was accepted
  double delay_s = 0.0;    // the delay compensation it was solved with
  CommandPlan commands;    // stage 0 at estimate + delay
  SolveSummary solve;
  double ff_excess_rad_s = 0.0;  // ControllerOutput::ff_excess_rad_s of that solve
};

// The hand-over between the two sides (one writer and one reader per buffer).
struct AsyncChannel {
  explicit AsyncChannel(int horizon);
  TripleBuffer<SolverRequest> requests;
  TripleBuffer<StartPlan> starts;
  TripleBuffer<PlanMessage> plans;
};

// The command cycle's half. Plan ages go into a preallocated histogram.
class AsyncCommandSide : public AsyncPlanner {
 public:
  AsyncCommandSide(AsyncChannel* channel, const OcpParams& ocp, const AsyncSolverOptions& o,
                   int histogram_max_us);
  void begin(double now_s, const ControllerInput& in, const Controller& controller) override;
  ControllerOutput command(double now_s, const ControllerInput& in) override;

  const LatencyHistogram& plan_age_us() const { return plan_age_us_; }
  long stale_cycles() const { return stale_cycles_; }     // plan older than max_plan_age_s
  long start_plan_cycles() const { return start_plan_cycles_; }  // no solver plan yet
  long plans_taken() const { return plans_taken_; }

 private:
  AsyncChannel* ch_;
  OcpParams ocp_;
  AsyncSolverOptions o_;
  uint64_t seq_ = 0, epoch_ = 0;
  CommandPlan start_;         // the converged start-up plan, until the solver's first one
  double start_time_s_ = 0.0;
  bool have_plan_ = false;    // ch_->plans.front() is of this epoch
  LatencyHistogram plan_age_us_;
  long stale_cycles_ = 0, start_plan_cycles_ = 0, plans_taken_ = 0;
};

// The solver's half: no clock and no thread; time enters as an argument.
class SolverWorker {
 public:
  // `controller`: the solver side's own controller (the command side keeps the core's one for
  // the start-up solves); same settings as the core's.
  SolverWorker(AsyncChannel* channel, std::unique_ptr<Controller> controller,
               const AsyncSolverOptions& o, int histogram_max_us);
  // Start-up only, before the thread runs (allocates): a converged solve and one real-time step
  // from `in`, so that the solver's one-time set-up (Ipopt's first OptimizeTNLP, its cold start
  // without multipliers) is done before RUN. Without it the first solve of the first start is a
  // cold converged solve (27 Ipopt iterations), whose plan arrives after the command side has
  // already counted daemon.max_consecutive_failures stale cycles under load: a DECEL at every
  // start. The result of the last of the two solves.
  SolveSummary warm_up(const ControllerInput& in);
  // Takes the newest request if it is new: predicts its estimate forward by the delay estimate
  // and solves. False when there was nothing (new) to solve.
  bool solve();
  // Hands the plan of the last solve() over, stamped done at done_s (daemon clock): the delay
  // estimate learns done_s - estimate time.
  void publish(double done_s);

  // The current delay compensation [s]: delay_quantile of the recent delays, <= max_delay_s.
  double delay_s() const { return delay_s_; }
  const Controller& controller() const { return *controller_; }
  long solves() const { return solves_; }
  long failed_solves() const { return failed_; }
  long adopted_starts() const { return adopted_; }
  const LatencyHistogram& solve_time_us() const { return solve_us_; }
  const LatencyHistogram& delay_us() const { return delay_us_; }

 private:
  static constexpr int kWindow = 64;  // recent delays the quantile is taken over
  AsyncChannel* ch_;
  std::unique_ptr<Controller> controller_;
  AsyncSolverOptions o_;
  uint64_t epoch_ = 0, served_seq_ = 0;
  double last_good_estimate_s_ = 0.0;
  double request_time_s_ = 0.0;
  bool pending_ = false;
  double delays_[kWindow] = {};
  double scratch_[kWindow] = {};
  int n_delays_ = 0, next_delay_ = 0;
  double delay_s_ = 0.0;
  long solves_ = 0, failed_ = 0, adopted_ = 0;
  LatencyHistogram solve_us_, delay_us_;
};

// SolverWorker on its own thread: real-time settings of its own (solver.async), then a solve at
// most every control period, back to back when a solve takes longer. The daemon clock is
// rt::now_ns() - start_ns.
class SolverThread {
 public:
  SolverThread(SolverWorker* worker, const rt::RtSettings& settings, int64_t period_ns,
               int64_t start_ns);
  ~SolverThread();
  SolverThread(const SolverThread&) = delete;
  SolverThread& operator=(const SolverThread&) = delete;
  void start();
  void stop();  // joins; idempotent
  // The real-time settings' failures (empty: all applied); valid after start() returned.
  const std::string& rt_messages() const { return rt_messages_; }
  long overruns() const { return timer_.overruns(); }

 private:
  void run();
  SolverWorker* worker_;
  rt::RtSettings settings_;
  int64_t start_ns_;
  rt::PeriodicTimer timer_;
  std::atomic<bool> stop_{false};
  std::mutex applied_mutex_;  // start(): blocks until run() has applied the thread's settings
  std::condition_variable applied_cv_;
  bool applied_ = false;
  std::string rt_messages_;
  std::thread thread_;
};

// Everything async mode needs, made at start-up (allocates there, never later).
struct AsyncSolver {
  AsyncSolver(int horizon, const OcpParams& ocp, const AsyncSolverOptions& o,
              std::unique_ptr<Controller> controller, int histogram_max_us)
      : channel(horizon), command(&channel, ocp, o, histogram_max_us),
        worker(&channel, std::move(controller), o, histogram_max_us), options(o) {}
  AsyncChannel channel;
  AsyncCommandSide command;
  SolverWorker worker;
  AsyncSolverOptions options;
};
// The solver side gets its own controller with the core's settings, warmed up at the
// trajectory's start (SolverWorker::warm_up); nullptr and *error when it cannot be made.
std::unique_ptr<AsyncSolver> make_async_solver(const PlatformParams& platform, const OcpParams& ocp,
                                               const SolverParams& solver,
                                               const Trajectory& trajectory, int histogram_max_us,
                                               std::string* error);

// The solver thread's real-time settings: solver.async's priority and CPU; cpu_affinity -1 with
// a pinned loop (loop_cpu >= 0) means the CPU after the loop's of the `cpus` online.
rt::RtSettings solver_rt_settings(const AsyncSolverOptions& o, int loop_cpu, int cpus);

}  // namespace skid
