#include "skid-nmpcd/solver_thread.hpp"

#include <condition_variable>
#include <mutex>

#include <algorithm>
#include <cmath>

namespace skid {

namespace {
Plan sized_plan(int horizon) {
  Plan p;
  p.resize(horizon);
  return p;
}
StartPlan sized_start(int horizon) {
  StartPlan s;
  s.plan = sized_plan(horizon);
  return s;
}
}  // namespace

AsyncChannel::AsyncChannel(int horizon) : starts(sized_start(horizon)) {}

// --- command side -------------------------------------------------------------------------------

AsyncCommandSide::AsyncCommandSide(AsyncChannel* channel, const OcpParams& ocp,
                                   const AsyncSolverOptions& o, int histogram_max_us)
    : ch_(channel), ocp_(ocp), o_(o), plan_age_us_(histogram_max_us) {}

void AsyncCommandSide::begin(double now_s, const ControllerInput& in, const Controller& controller) {
  // The start-up solve ran in this thread, so the solver side is handed its plan to continue
  // from (published before the first request of the epoch, so it is there when that arrives).
  ++epoch_;
  StartPlan& s = ch_->starts.back();
  s.epoch = epoch_;
  s.time_s = now_s;
  s.traj_time_s = in.time_s;
  s.plan = controller.fallback_plan();  // same sizes: no allocation
  ch_->starts.publish();
  controller.command_plan(now_s, &start_);
  start_time_s_ = now_s;
  have_plan_ = false;
}

ControllerOutput AsyncCommandSide::command(double now_s, const ControllerInput& in) {
  SolverRequest& rq = ch_->requests.back();
  rq.seq = ++seq_;
  rq.epoch = epoch_;
  rq.time_s = now_s;
  rq.in = in;
  ch_->requests.publish();

  if (ch_->plans.update()) {
    have_plan_ = ch_->plans.front().epoch == epoch_;  // an older epoch's plan is never used
    plans_taken_ += have_plan_;
  }
  const PlanMessage* m = have_plan_ ? &ch_->plans.front() : nullptr;
  const CommandPlan& plan = m ? m->commands : start_;
  const double age_s = now_s - (m ? m->estimate_time_s : start_time_s_);
  plan_age_us_.add(std::max(0.0, age_s * 1e6));
  start_plan_cycles_ += m == nullptr;

  ControllerOutput out;
  // The floor of the plan's stage at now (skid/wheel_floor.hpp), sampled as the command is.
  out.command_floor = ocp_.stage_lower(plan.sample_floor(now_s));
  out.command = plan.sample(now_s).cwiseMax(out.command_floor).cwiseMin(ocp_.u_max);
  // Too old: the existing fallback (this plan, shifted, is the last accepted one), counted
  // towards daemon.max_consecutive_failures by the core, which then decelerates.
  out.fallback = !(age_s <= o_.max_plan_age_s);
  stale_cycles_ += out.fallback;
  if (m) {
    out.solve = m->solve;
    out.ff_excess_rad_s = m->ff_excess_rad_s;
  } else {
    out.solve.status = SolveStatus::kConverged;  // the start-up solve
  }
  out.solve.solve_time_us = 0.0;  // not solved in this cycle (the solver thread's own statistics)
  return out;
}

// --- solver side --------------------------------------------------------------------------------

SolverWorker::SolverWorker(AsyncChannel* channel, std::unique_ptr<Controller> controller,
                           const AsyncSolverOptions& o, int histogram_max_us)
    : ch_(channel), controller_(std::move(controller)), o_(o), solve_us_(histogram_max_us),
      delay_us_(histogram_max_us) {}

SolveSummary SolverWorker::warm_up(const ControllerInput& in) {
  controller_->initialise(in);
  return controller_->step(in).solve;
}

bool SolverWorker::solve() {
  ch_->requests.update();
  const SolverRequest& rq = ch_->requests.front();
  if (rq.seq == 0 || rq.seq == served_seq_) return false;
  if (rq.epoch != epoch_) {
    // A new start: continue from the command side's converged start-up plan.
    ch_->starts.update();
    const StartPlan& s = ch_->starts.front();
    if (s.epoch != rq.epoch) return false;  // (published first: not reached)
    controller_->adopt(s.plan, s.traj_time_s);
    epoch_ = rq.epoch;
    last_good_estimate_s_ = s.time_s;
    ++adopted_;
  }
  served_seq_ = rq.seq;
  // Delay compensation: the plan takes effect about delay_s_ after its estimate, so the solve
  // starts from the estimate predicted that far on the current wheel speeds, and the reference
  // window starts that much later (on the trajectory clock: at its rate).
  const double d = delay_s_;
  ControllerInput in = rq.in;
  if (d > 0.0) {
    in.pose = controller_->model().step(controller_->ocp().integrator, rq.in.pose,
                                        rq.in.wheel_speeds, d);
    in.time_s += rq.in.clock.elapsed_s(d);
    in.clock.rate = rq.in.clock.rate_after(d);
  }
  const ControllerOutput out = controller_->step(in);
  ++solves_;
  failed_ += out.fallback;
  solve_us_.add(out.solve.solve_time_us);
  if (!out.fallback) last_good_estimate_s_ = rq.time_s;

  PlanMessage& m = ch_->plans.back();
  m.epoch = epoch_;
  m.request_seq = rq.seq;
  m.estimate_time_s = last_good_estimate_s_;
  m.usable = !out.fallback;
  m.delay_s = d;
  m.solve = out.solve;
  m.ff_excess_rad_s = out.ff_excess_rad_s;
  controller_->command_plan(rq.time_s + d, &m.commands);
  request_time_s_ = rq.time_s;
  pending_ = true;
  return true;
}

void SolverWorker::publish(double done_s) {
  if (!pending_) return;
  pending_ = false;
  ch_->plans.publish();
  const double delay = std::max(0.0, done_s - request_time_s_);
  delay_us_.add(delay * 1e6);
  delays_[next_delay_] = delay;
  next_delay_ = (next_delay_ + 1) % kWindow;
  n_delays_ = std::min(n_delays_ + 1, kWindow);
  std::copy(delays_, delays_ + n_delays_, scratch_);
  const int k = std::min(n_delays_ - 1, static_cast<int>(o_.delay_quantile * n_delays_));
  std::nth_element(scratch_, scratch_ + k, scratch_ + n_delays_);
  delay_s_ = std::min(o_.max_delay_s, scratch_[k]);
}

// --- thread -------------------------------------------------------------------------------------

SolverThread::SolverThread(SolverWorker* worker, const rt::RtSettings& settings, int64_t period_ns,
                           int64_t start_ns)
    : worker_(worker), settings_(settings), start_ns_(start_ns), timer_(period_ns) {}

SolverThread::~SolverThread() { stop(); }

void SolverThread::start() {
  thread_ = std::thread([this] { run(); });
  // Start-up, not the real-time path: wait, blocked, until the thread has applied its settings.
  // Not a yield loop: a SCHED_FIFO caller yields only to its own priority, so a lower-priority
  // solver thread on the same CPU would never run to set the flag.
  std::unique_lock<std::mutex> lock(applied_mutex_);
  applied_cv_.wait(lock, [this] { return applied_; });
}

void SolverThread::stop() {
  stop_.store(true, std::memory_order_relaxed);
  if (thread_.joinable()) thread_.join();
}

void SolverThread::run() {
  rt_messages_ = rt::apply_rt_settings(settings_).messages;  // before the loop: may allocate
  rt::prefault_stack();
  {
    std::lock_guard<std::mutex> lock(applied_mutex_);
    applied_ = true;
  }
  applied_cv_.notify_one();
  timer_.start(rt::now_ns() + timer_.period_ns());
  while (!stop_.load(std::memory_order_relaxed)) {
    // At most one solve per control period (there is no newer estimate before); back to back
    // when a solve takes longer (the timer skips the missed ticks).
    timer_.wait();
    if (worker_->solve()) worker_->publish(rt::ns_to_s(rt::now_ns() - start_ns_));
  }
}

std::unique_ptr<AsyncSolver> make_async_solver(const PlatformParams& platform, const OcpParams& ocp,
                                               const SolverParams& solver,
                                               const Trajectory& trajectory, int histogram_max_us,
                                               std::string* error) {
  std::unique_ptr<Controller> c = Controller::make(platform, ocp, solver, trajectory, error);
  if (!c) return nullptr;
  auto async = std::make_unique<AsyncSolver>(ocp.horizon, ocp, solver.async, std::move(c),
                                             histogram_max_us);
  // At the start pose at rest: the solve of a start (adopt) then has multipliers to begin from.
  // A failed warm-up is no error: the first solve is then cold, as it would have been.
  ControllerInput in;
  in.pose = trajectory.sample(0.0).pose;
  async->worker.warm_up(in);
  return async;
}

rt::RtSettings solver_rt_settings(const AsyncSolverOptions& o, int loop_cpu, int cpus) {
  rt::RtSettings s;
  s.fifo_priority = o.fifo_priority;
  s.cpu = o.cpu_affinity;
  if (s.cpu < 0 && loop_cpu >= 0 && cpus > 1) s.cpu = (loop_cpu + 1) % cpus;
  s.lock_memory = false;  // the process's mlockall is the loop's setting (daemon.realtime)
  return s;
}

}  // namespace skid
