// The NLP solver interface and its settings; backends: Ipopt (src/solver/ipopt/), SQP-RTI
// (src/solver/rti/, skid/rti.hpp).
#pragma once
#include <map>
#include <memory>
#include <string>

#include "skid/ocp.hpp"

namespace skid {

enum class SolverBackend { kIpopt, kRti };
enum class HessianMode { kLimitedMemory, kExact, kGaussNewton };

// Settings every backend reads.
struct CommonSolverOptions {
  double tol = 1e-6;
  int max_iter_init = 200;  // converged initial solve
  int max_iter = 1;         // per control cycle (real-time iteration)
};

// rti only (always Gauss-Newton).
struct RtiOptions {
  int qp_max_iter = 30;  // interior-point iterations per QP
  // QP complementarity / residual tolerance of a real-time step and of the converged start-up
  // solve. Bounds hold to 1e-8 whatever the tolerance (solver/rti/ipm.hpp, feas_tol).
  double qp_tol = 1e-6;
  double qp_tol_init = 1e-8;
  template <typename F>
  void for_each_field(F&& f) {  // solver.rti.*
    f("qp_max_iter", &qp_max_iter);
    f("qp_tol", &qp_tol);
    f("qp_tol_init", &qp_tol_init);
  }
};

// Ipopt only.
struct IpoptOptions {
  HessianMode hessian = HessianMode::kLimitedMemory;
  // Extra Ipopt options (name -> value as text; numeric/integer/string detected by Ipopt's type).
  std::map<std::string, std::string> options;
  template <typename F>
  void for_each_field(F&& f) {  // solver.ipopt.*
    f("hessian", &hessian);
    f("options", &options);
  }
};

// Where skid-nmpcd runs the solver (docs/daemon.md, "Solver threading"): inside the command
// cycle (sync), or in a thread of its own that hands time-stamped plans to the command cycle,
// which never waits for it (async). Settings only: the core starts no threads.
enum class SolverThreading { kSync, kAsync };

// solver.async (used with threading: async).
struct AsyncSolverOptions {
  // The command cycle takes the fallback (the newest plan, shifted, counted towards
  // daemon.max_consecutive_failures) when the newest plan's estimate is older than this.
  // 50 ms: as long as RUN continues on predicted wheel speeds (daemon.wheel_predict_s), so that
  // with K = 50 failures at 1 kHz a solver that stops delivering decelerates 100 ms after its
  // last estimate, the wheel-speed timeout; and far above the plan age of a solver thread that
  // keeps up under load (the summary's async.plan_age_us; docs/results.md, "Soak").
  double max_plan_age_s = 0.05;
  // Delay compensation: each solve starts from the estimate predicted forward by this quantile of
  // the recent hand-over delays (estimate to published plan), at most max_delay_s.
  double delay_quantile = 0.9;
  double max_delay_s = 0.01;
  // The solver thread's own SCHED_FIFO priority (0: normal scheduling, the default); below the
  // command loop's daemon.realtime.fifo_priority, so that the command thread preempts it on one
  // CPU. Not FIFO by default: a solver that is busy all the time (Ipopt) at SCHED_FIFO uses up
  // the kernel's real-time budget (sched_rt_runtime_us, 95 % of each second) and the throttling
  // then stops every FIFO thread of that CPU for the rest of the second (docs/results.md,
  // "Soak").
  int fifo_priority = 0;
  // Its CPU: -1 = another CPU than the loop's when daemon.realtime.cpu_affinity pins the loop
  // (the next one), else unpinned; >= 0: this CPU.
  int cpu_affinity = -1;
  template <typename F>
  void for_each_field(F&& f) {  // solver.async.*
    f("max_plan_age_s", &max_plan_age_s);
    f("delay_quantile", &delay_quantile);
    f("max_delay_s", &max_delay_s);
    f("fifo_priority", &fifo_priority);
    f("cpu_affinity", &cpu_affinity);
  }
};

struct SolverParams {
  SolverBackend backend = SolverBackend::kRti;  // the one that fits the 1 ms cycle (README)
  CommonSolverOptions common;
  RtiOptions rti;
  IpoptOptions ipopt;
  SolverThreading threading = SolverThreading::kSync;
  AsyncSolverOptions async;

  bool IsValid(std::string* error) const;
  // The YAML keys, f(key, &field), in the config files' order (src/config/config_section.hpp walks
  // them).
  // common's keys sit directly in "solver"; rti, ipopt and async are subsections.
  template <typename F>
  void for_each_field(F&& f) {
    f("backend", &backend);
    f("tol", &common.tol);
    f("max_iter_init", &common.max_iter_init);
    f("max_iter", &common.max_iter);
    f("rti", &rti);
    f("ipopt", &ipopt);
    f("threading", &threading);  // docs/daemon.md, "Solver threading"
    f("async", &async);
  }
};

enum class SolveStatus {
  kConverged,       // tolerance met
  kIterationLimit,  // iteration budget used (the normal outcome of a real-time step)
  kFailed,          // solver error / restoration failure / infeasible QP
  kNonFinite,       // NaN or Inf in the result or the inputs
};
const char* to_string(SolveStatus s);

// The QPs of one solve (rti; all zero for Ipopt): interior-point iterations summed over the
// SQP iterations, the final residuals (inf-norm) and mean complementarity of the last QP.
struct QpInfo {
  int iterations = 0;
  double res_stationarity = 0.0;
  double res_primal = 0.0;        // dynamics and inequality (slack) residuals
  double mu = 0.0;                // complementarity: mean lambda * t
};

struct SolveSummary {
  SolveStatus status = SolveStatus::kFailed;
  int iterations = 0;
  double objective = 0.0;
  double constraint_violation = 0.0;  // max |g - clamp(g)| incl. bounds
  double solve_time_us = 0.0;         // wall time of the call (the only clock read in the core)
  QpInfo qp;
  bool usable() const { return status == SolveStatus::kConverged || status == SolveStatus::kIterationLimit; }
  std::string BriefReport() const;
};

// A backend owns its warm start (primal and dual). Typical use per control cycle:
//   solver.shift(elapsed_s); summary = solver.solve(input, false); u = solver.plan().u[1];
class Solver {
 public:
  virtual ~Solver() = default;
  virtual const char* name() const = 0;
  // Solve for `in`: to convergence (initialisation, max_iter_init) or with the real-time budget.
  virtual SolveSummary solve(const OcpInput& in, bool converge) = 0;
  // Move the warm start forward by shift_s seconds (primal and dual, interpolated).
  virtual void shift(double shift_s) = 0;
  // Replace the primal warm start (duals reset).
  virtual void reset(const Plan& guess) = 0;
  virtual const Plan& plan() const = 0;
};

std::unique_ptr<Solver> make_solver(const Model& model, const OcpParams& ocp,
                                    const SolverParams& params, std::string* error);
std::unique_ptr<Solver> make_ipopt_solver(const Model& model, const OcpParams& ocp,
                                          const SolverParams& params, std::string* error);

}  // namespace skid
