// Ipopt 3.11 backend: one IpoptApplication and one TNLP, built at construction and reused
// (ReOptimizeTNLP) with a primal-dual warm start.
#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <IpUtils.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <set>
#include <vector>

#include "skid/solver.hpp"

namespace skid {
namespace {

using Ipopt::Index;
using Ipopt::Number;

constexpr double kIpoptInf = 2e19;  // Ipopt's default nlp_{lower,upper}_bound_inf is +-1e19
constexpr double kWarmMu = 1e-6;      // barrier parameter of the warm-started solves
// x_0 and u_0 (variables 0..4) are pinned to the measured state and the last command. Ipopt gets
// them as fixed variables (lower bound == upper bound, fixed_variable_treatment make_parameter:
// they leave its KKT system) instead of the NLP's five equality rows 0..4, which the TNLP leaves
// out; its rows are the NLP's from row kPinned on (docs/ipopt_profile.md).
constexpr int kPinned = 5;

bool all_finite(const std::vector<double>& v) {
  for (double a : v)
    if (!std::isfinite(a)) return false;
  return true;
}

// Shift `nblocks` blocks of `width` values (block b at a[offset + b * stride]) by q stages with
// linear interpolation, in place. Beyond the last block: linear extrapolation (clamped into
// [lo, hi] when given) or hold.
void shift_blocks(double* a, int offset, int stride, int width, int nblocks, double q,
                  bool extrapolate, const double* lo = nullptr, const double* hi = nullptr) {
  if (nblocks < 1 || !(q > 0.0)) return;
  double last[5], slope[5];
  const int L = nblocks - 1;
  for (int i = 0; i < width; ++i) {
    last[i] = a[offset + L * stride + i];
    slope[i] = (extrapolate && L >= 1) ? last[i] - a[offset + (L - 1) * stride + i] : 0.0;
  }
  for (int b = 0; b < nblocks; ++b) {
    const double s = b + q;
    for (int i = 0; i < width; ++i) {
      double v;
      if (s >= L) {
        v = last[i] + (s - L) * slope[i];
        if (lo) v = std::max(v, lo[i]);
        if (hi) v = std::min(v, hi[i]);
      } else {
        const int j = static_cast<int>(s);
        const double f = s - j;
        v = (1.0 - f) * a[offset + j * stride + i] + f * a[offset + (j + 1) * stride + i];
      }
      a[offset + b * stride + i] = v;
    }
  }
}

class SkidTnlp;

class IpoptSolver final : public Solver {
 public:
  IpoptSolver(const Model& model, const OcpParams& ocp, const SolverParams& params);
  bool init(std::string* error);
  const char* name() const override { return "ipopt"; }
  SolveSummary solve(const OcpInput& in, bool converge) override;
  void shift(double shift_s) override;
  void reset(const Plan& guess) override;
  const Plan& plan() const override { return plan_; }

  // State shared with the TNLP (kept here so that the TNLP stays a thin adapter).
  MultipleShootingNlp nlp;
  SolverParams params;
  int n, m;
  std::vector<double> z, lambda, zl, zu;          // accepted warm start
  std::vector<double> zc, lambdac, zlc, zuc;      // candidate from finalize_solution
  std::vector<double> zlo, zhi, glo, ghi, gbuf;   // bounds, constraint scratch
  // The NLP's whole Jacobian (its first kPinned entries are the pinning rows) and multipliers
  // with zeros for the pinning rows: scratch of the TNLP callbacks, sized once.
  std::vector<int> jrows, jcols;
  std::vector<double> jbuf, lambda_full;
  double obj_c = 0.0;
  bool have_candidate = false;
  int iter_count = 0;

 private:
  enum class Mode { kNone, kCold, kConverge, kRealTime };
  void set_mode(Mode mode);
  void set_str(const char* k, const char* v);
  void set_num(const char* k, double v);
  void set_int(const char* k, int v);
  double violation(const std::vector<double>& x);
  void consistent_bound_duals(double mu);
  void refresh_stage_floors();

  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp_;
  std::set<std::string> user_keys_;
  Plan plan_;
  Mode mode_ = Mode::kNone;
  bool optimized_once_ = false;
  bool have_duals_ = false;
};

class SkidTnlp final : public Ipopt::TNLP {
 public:
  explicit SkidTnlp(IpoptSolver* s) : s_(s) {}

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = s_->n;
    m = s_->m - kPinned;
    nnz_jac_g = s_->nlp.jacobian_nnz() - kPinned;
    nnz_h_lag = s_->nlp.hessian_nnz();
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = std::max(s_->zlo[i], -kIpoptInf);
      x_u[i] = std::min(s_->zhi[i], kIpoptInf);
    }
    const OcpInput& in = s_->nlp.input();
    for (int i = 0; i < 3; ++i) x_l[i] = x_u[i] = in.x0[i];
    for (int i = 0; i < 2; ++i) x_l[3 + i] = x_u[3 + i] = in.u0[i];
    for (Index i = 0; i < m; ++i) {
      g_l[i] = s_->glo[kPinned + i];
      g_u[i] = s_->ghi[kPinned + i];
    }
    return true;
  }
  bool get_constraints_linearity(Index m, LinearityType* t) override {
    const int first_nonlin = MultipleShootingNlp::dynamics_row(0);
    const int end_nonlin = MultipleShootingNlp::dynamics_row(s_->nlp.horizon());
    for (Index i = 0; i < m; ++i) {
      const int row = kPinned + i;
      t[i] = (row < first_nonlin || row >= end_nonlin) ? LINEAR : NON_LINEAR;
    }
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L,
                          Number* z_U, Index m, bool init_lambda, Number* lambda) override {
    if (init_x) std::copy(s_->z.begin(), s_->z.end(), x);
    if (init_z) {
      std::copy(s_->zl.begin(), s_->zl.end(), z_L);
      std::copy(s_->zu.begin(), s_->zu.end(), z_U);
    }
    if (init_lambda) std::copy(s_->lambda.begin() + kPinned, s_->lambda.end(), lambda);
    (void)n;
    (void)m;
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& obj) override {
    obj = s_->nlp.cost(x);
    return std::isfinite(obj);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* g) override {
    s_->nlp.cost_gradient(x, g);
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index m, Number* g) override {
    s_->nlp.constraints(x, s_->gbuf.data());
    std::copy(s_->gbuf.begin() + kPinned, s_->gbuf.begin() + kPinned + m, g);
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index nele, Index* rows, Index* cols,
                  Number* values) override {
    if (values == nullptr) {
      for (Index p = 0; p < nele; ++p) {
        rows[p] = s_->jrows[kPinned + p] - kPinned;
        cols[p] = s_->jcols[kPinned + p];
      }
    } else {
      s_->nlp.jacobian_values(x, s_->jbuf.data());
      std::copy(s_->jbuf.begin() + kPinned, s_->jbuf.begin() + kPinned + nele, values);
    }
    return true;
  }
  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool,
              Index, Index* rows, Index* cols, Number* values) override {
    if (s_->params.ipopt.hessian == HessianMode::kLimitedMemory) return false;
    if (values == nullptr) {
      s_->nlp.hessian_structure(rows, cols);
      return true;
    }
    const auto kind = s_->params.ipopt.hessian == HessianMode::kExact
                          ? MultipleShootingNlp::HessianKind::kExact
                          : MultipleShootingNlp::HessianKind::kGaussNewton;
    std::copy(lambda, lambda + (s_->m - kPinned), s_->lambda_full.begin() + kPinned);
    s_->nlp.hessian_values(kind, x, obj_factor, s_->lambda_full.data(), values);
    return true;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    s_->iter_count = iter;
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda,
                         Number obj_value, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    std::copy(x, x + n, s_->zc.begin());
    std::copy(z_L, z_L + n, s_->zlc.begin());
    std::copy(z_U, z_U + n, s_->zuc.begin());
    std::fill(s_->lambdac.begin(), s_->lambdac.begin() + kPinned, 0.0);
    std::copy(lambda, lambda + m, s_->lambdac.begin() + kPinned);
    s_->obj_c = obj_value;
    s_->have_candidate = true;
  }

 private:
  IpoptSolver* s_;
};

IpoptSolver::IpoptSolver(const Model& model, const OcpParams& ocp, const SolverParams& p)
    : nlp(model, ocp), params(p), n(nlp.num_variables()), m(nlp.num_constraints()) {
  for (auto* v : {&z, &zl, &zu, &zc, &zlc, &zuc, &zlo, &zhi}) v->assign(n, 0.0);
  for (auto* v : {&lambda, &lambdac, &glo, &ghi, &gbuf, &lambda_full}) v->assign(m, 0.0);
  nlp.bounds(zlo.data(), zhi.data(), glo.data(), ghi.data());
  const int nnz = nlp.jacobian_nnz();
  jrows.assign(nnz, 0);
  jcols.assign(nnz, 0);
  jbuf.assign(nnz, 0.0);
  nlp.jacobian_structure(jrows.data(), jcols.data());
  plan_.resize(nlp.horizon());
  // Default guess: mid-range wheel speeds at the origin (callers reset() with a real guess).
  for (int k = 0; k < nlp.horizon(); ++k)
    for (int i = 0; i < 2; ++i)
      z[MultipleShootingNlp::u_index(k) + i] = 0.5 * (ocp.u_min[i] + ocp.u_max[i]);
  nlp.z_to_plan(z.data(), &plan_);
}

void IpoptSolver::set_str(const char* k, const char* v) {
  if (!user_keys_.count(k)) app_->Options()->SetStringValue(k, v);
}
void IpoptSolver::set_num(const char* k, double v) {
  if (!user_keys_.count(k)) app_->Options()->SetNumericValue(k, v);
}
void IpoptSolver::set_int(const char* k, int v) {
  if (!user_keys_.count(k)) app_->Options()->SetIntegerValue(k, v);
}

bool IpoptSolver::init(std::string* error) {
  try {
    app_ = new Ipopt::IpoptApplication(false /*no console*/, false);
    auto opt = app_->Options();
    opt->SetIntegerValue("print_level", 0);
    opt->SetStringValue("sb", "yes");
    opt->SetNumericValue("tol", params.common.tol);
    opt->SetStringValue("hessian_approximation",
                        params.ipopt.hessian == HessianMode::kLimitedMemory ? "limited-memory" : "exact");
    // With one iteration per call L-BFGS has no curvature pairs yet (its memory restarts on
    // every call), so its Hessian is limited_memory_init_val * I. Ipopt's default 1 is far below
    // the cost's curvature (weights 0.2-20), so the commands sit far from the converged ones; 10
    // brings them close, and smaller values are unstable at times (docs/ipopt_profile.md has the
    // figures).
    if (params.ipopt.hessian == HessianMode::kLimitedMemory)
      opt->SetNumericValue("limited_memory_init_val", 10.0);
    // Ipopt recomputes least-squares multipliers (an extra factorisation and solve) once the
    // iterate is feasible in limited-memory mode; the warm-started multipliers are better, and
    // the call a third cheaper at the same commands (docs/ipopt_profile.md, "Options the
    // backend sets").
    opt->SetStringValue("recalc_y", "no");
    // Per-call overhead (each option's effect: docs/ipopt_profile.md).
    opt->SetStringValue("mu_strategy", "monotone");
    opt->SetStringValue("nlp_scaling_method", "none");
    opt->SetIntegerValue("mumps_scaling", 0);
    opt->SetIntegerValue("mumps_permuting_scaling", 0);
    opt->SetIntegerValue("mumps_pivot_order", 0);
    opt->SetIntegerValue("mumps_mem_percent", 5);
    opt->SetStringValue("jac_d_constant", "yes");
    opt->SetStringValue("fixed_variable_treatment", "make_parameter");  // x_0, u_0: see kPinned
    opt->SetIntegerValue("max_soc", 0);
    opt->SetStringValue("fast_step_computation", "yes");
    // A true warm start: do not push the previous solution and its multipliers off the bounds.
    opt->SetNumericValue("warm_start_bound_push", 1e-9);
    opt->SetNumericValue("warm_start_bound_frac", 1e-9);
    opt->SetNumericValue("warm_start_slack_bound_push", 1e-9);
    opt->SetNumericValue("warm_start_slack_bound_frac", 1e-9);
    opt->SetNumericValue("warm_start_mult_bound_push", 1e-9);
    // User options: integer, then numeric, then string (Ipopt rejects the wrong type).
    for (const auto& kv : params.ipopt.options) {
      const std::string& k = kv.first;
      const std::string& v = kv.second;
      bool ok = false;
      char* end = nullptr;
      const long iv = std::strtol(v.c_str(), &end, 10);
      if (end && *end == '\0') ok = opt->SetIntegerValue(k, static_cast<Index>(iv));
      if (!ok) {
        end = nullptr;
        const double dv = std::strtod(v.c_str(), &end);
        if (end && *end == '\0') ok = opt->SetNumericValue(k, dv);
      }
      if (!ok) ok = opt->SetStringValue(k, v);
      if (!ok) {
        if (error) *error = "solver.ipopt.options." + k + ": unknown Ipopt option or bad value '" + v + "'";
        return false;
      }
      user_keys_.insert(k);
    }
    if (app_->Initialize("") != Ipopt::Solve_Succeeded) {
      if (error) *error = "solver: Ipopt initialisation failed";
      return false;
    }
    // The TNLP drops the pinning rows as the first kPinned Jacobian entries (rows 0..4): check
    // that the NLP's layout still says so.
    for (int p = 0; p < static_cast<int>(jrows.size()); ++p)
      if ((p < kPinned) != (jrows[p] < kPinned) || (p < kPinned && jcols[p] != p)) {
        if (error) *error = "solver: the NLP's pinning rows are not the first Jacobian entries";
        return false;
      }
    tnlp_ = new SkidTnlp(this);
  } catch (...) {
    if (error) *error = "solver: Ipopt threw during initialisation";
    return false;
  }
  return true;
}

void IpoptSolver::set_mode(Mode mode) {
  if (mode == mode_) return;
  const bool warm = mode != Mode::kCold;
  set_str("warm_start_init_point", warm ? "yes" : "no");
  set_num("mu_init", warm ? kWarmMu : 0.1);
  set_int("max_iter", mode == Mode::kRealTime ? params.common.max_iter : params.common.max_iter_init);
  // Every step of a real-time iteration is taken (no line search); the converged solve keeps
  // the filter line search for robustness from a rough guess.
  set_str("accept_every_trial_step", mode == Mode::kRealTime ? "yes" : "no");
  mode_ = mode;
}

double IpoptSolver::violation(const std::vector<double>& x) {
  nlp.constraints(x.data(), gbuf.data());
  double v = 0.0;
  for (int i = 0; i < m; ++i)
    v = std::max(v, std::max(glo[i] - gbuf[i], gbuf[i] - ghi[i]));
  for (int i = 0; i < n; ++i) v = std::max(v, std::max(zlo[i] - x[i], x[i] - zhi[i]));
  return v;
}

// The stages' lower wheel bounds move with the reference window (ReferenceWindow::u_lo,
// skid/wheel_floor.hpp). Where one moved, the warm start is kept interior and its multiplier put
// back on the central path at the new slack: a multiplier of an active u_min is wrong for a
// released floor 0.1 rad/s lower. No allocation.
void IpoptSolver::refresh_stage_floors() {
  const OcpInput& in = nlp.input();
  for (int k = 1; k < nlp.horizon(); ++k) {
    const Vec2 lo = nlp.params().stage_lower(in.ref.u_lo[k]);
    for (int i = 0; i < 2; ++i) {
      const int j = MultipleShootingNlp::u_index(k) + i;
      bool moved = lo[i] != zlo[j];
      zlo[j] = lo[i];
      const double inside = lo[i] + std::min(1e-6, 1e-3 * (zhi[j] - lo[i]));
      if (z[j] < inside) {  // also a shifted tail extrapolated below its floor
        z[j] = inside;
        moved = true;
      }
      if (moved && have_duals_) zl[j] = kWarmMu / std::max(z[j] - lo[i], 1e-9);
    }
  }
}

// Bound multipliers on the central path for barrier parameter mu: z = mu / slack.
void IpoptSolver::consistent_bound_duals(double mu) {
  for (int i = 0; i < n; ++i) {
    zl[i] = std::isfinite(zlo[i]) ? mu / std::max(z[i] - zlo[i], 1e-9) : 0.0;
    zu[i] = std::isfinite(zhi[i]) ? mu / std::max(zhi[i] - z[i], 1e-9) : 0.0;
  }
}

SolveSummary IpoptSolver::solve(const OcpInput& in, bool converge) {
  SolveSummary s;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed_us = [&] {
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
        .count();
  };
  bool finite = in.x0.allFinite() && in.u0.allFinite();
  for (size_t k = 0; finite && k < in.ref.pose.size(); ++k)
    finite = in.ref.pose[k].allFinite();
  for (size_t k = 0; finite && k < in.ref.rate.size(); ++k)
    finite = in.ref.rate[k].allFinite();
  for (size_t k = 0; finite && k < in.ref.u_ff.size(); ++k)
    finite = in.ref.u_ff[k].allFinite();
  if (!finite) {
    s.status = SolveStatus::kNonFinite;
    s.solve_time_us = elapsed_us();
    return s;
  }
  nlp.set_input(in);
  refresh_stage_floors();
  set_mode(!have_duals_ ? Mode::kCold : (converge ? Mode::kConverge : Mode::kRealTime));
  have_candidate = false;
  iter_count = 0;
  Ipopt::ApplicationReturnStatus st = Ipopt::Internal_Error;
  try {
    st = optimized_once_ ? app_->ReOptimizeTNLP(tnlp_) : app_->OptimizeTNLP(tnlp_);
    // ReOptimizeTNLP needs the structures of a first run that got as far as a solution.
    if (!optimized_once_ && have_candidate) {
      optimized_once_ = true;
      // From now on the same sparsity structure: Ipopt keeps its spaces and the Jacobian and
      // Hessian structure (-2 % per call). Its MUMPS interface still redoes the symbolic analysis.
      // Bounds (the pinned x_0, u_0) are still read on every call (docs/ipopt_profile.md).
      set_str("warm_start_same_structure", "yes");
    }
  } catch (...) {
    st = Ipopt::NonIpopt_Exception_Thrown;
  }
  s.iterations = iter_count;
  switch (st) {
    case Ipopt::Solve_Succeeded:
    case Ipopt::Solved_To_Acceptable_Level: s.status = SolveStatus::kConverged; break;
    case Ipopt::Maximum_Iterations_Exceeded:
    case Ipopt::Maximum_CpuTime_Exceeded: s.status = SolveStatus::kIterationLimit; break;
    default: s.status = SolveStatus::kFailed; break;
  }
  if (!have_candidate) {
    s.status = SolveStatus::kFailed;
  } else if (!all_finite(zc) || !all_finite(lambdac) || !all_finite(zlc) || !all_finite(zuc) ||
             !std::isfinite(obj_c)) {
    s.status = SolveStatus::kNonFinite;
  } else if (s.status == SolveStatus::kFailed) {
    // Not committed: the warm start stays the last usable one (what a caller falls back to).
    s.objective = obj_c;
    s.constraint_violation = violation(zc);
  } else {
    z.swap(zc);
    lambda.swap(lambdac);
    zl.swap(zlc);
    zu.swap(zuc);
    have_duals_ = true;
    nlp.z_to_plan(z.data(), &plan_);
    s.objective = obj_c;
    s.constraint_violation = violation(z);
  }
  s.solve_time_us = elapsed_us();
  return s;
}

void IpoptSolver::shift(double shift_s) {
  const double dt = nlp.params().stage_dt_s;
  if (!(shift_s > 0.0) || !std::isfinite(shift_s)) return;
  const double q = shift_s / dt;
  const int N = nlp.horizon();
  // Primal: the tail extrapolates linearly (u clamped into its bounds). For u this keeps the
  // last rate row at its value: holding u instead moves an active acceleration bound off its
  // multiplier, and the next step is then cut short by the fraction-to-the-boundary rule.
  // Duals hold at the tail.
  using Nlp = MultipleShootingNlp;
  constexpr int stride = Nlp::kStageStride, nx = Pose::RowsAtCompileTime,
                nu = WheelSpeeds::RowsAtCompileTime;
  shift_blocks(z.data(), Nlp::x_index(0), stride, nx, N + 1, q, true);
  const OcpParams& o = nlp.params();
  // The lowest floor a stage can have (OcpParams::stage_lower): the next solve's bounds are
  // those of the next window (refresh_stage_floors).
  const Vec2 u_lo = o.u_lower().cwiseMin(0.0);
  shift_blocks(z.data(), Nlp::u_index(0), stride, nu, N, q, true, u_lo.data(), o.u_max.data());
  for (auto* v : {&zl, &zu}) {
    shift_blocks(v->data(), Nlp::x_index(0), stride, nx, N + 1, q, false);
    shift_blocks(v->data(), Nlp::u_index(0), stride, nu, N, q, false);
  }
  shift_blocks(lambda.data(), Nlp::dynamics_row(0), nx, nx, N, q, false);
  shift_blocks(lambda.data(), nlp.rate_row(0), nu, nu, N - 1, q, false);
  // Interpolation keeps u inside its bounds; the x_0 / u_0 rows keep their multipliers.
  nlp.z_to_plan(z.data(), &plan_);
}

void IpoptSolver::reset(const Plan& guess) {
  // A guess equal to the current warm start (the controller's fallback after an unusable solve,
  // which is never committed) keeps its multipliers: one iteration from zero multipliers is poor.
  bool same = have_duals_;
  for (int k = 0; same && k <= nlp.horizon(); ++k) {
    const int kx = std::min<int>(k, static_cast<int>(guess.x.size()) - 1);
    same = kx >= 0 && (guess.x[kx] - Pose(&z[MultipleShootingNlp::x_index(k)])).lpNorm<Eigen::Infinity>() <= 1e-9;
    if (same && k < nlp.horizon()) {
      const int ku = std::min<int>(k, static_cast<int>(guess.u.size()) - 1);
      same = ku >= 0 && (guess.u[ku] - WheelSpeeds(&z[MultipleShootingNlp::u_index(k)])).lpNorm<Eigen::Infinity>() <= 1e-9;
    }
  }
  if (same) return;
  nlp.plan_to_z(guess, z.data());
  // Keep the guess strictly inside the bounds, so the warm start is interior.
  for (int i = 0; i < n; ++i) {
    const double span = zhi[i] - zlo[i];
    const double eps = std::isfinite(span) ? std::min(1e-6, 1e-3 * span) : 0.0;
    if (std::isfinite(zlo[i])) z[i] = std::max(z[i], zlo[i] + eps);
    if (std::isfinite(zhi[i])) z[i] = std::min(z[i], zhi[i] - eps);
    if (!std::isfinite(z[i])) z[i] = 0.0;
  }
  std::fill(lambda.begin(), lambda.end(), 0.0);
  if (have_duals_) consistent_bound_duals(kWarmMu);
  nlp.z_to_plan(z.data(), &plan_);
}

}  // namespace

std::unique_ptr<Solver> make_ipopt_solver(const Model& model, const OcpParams& ocp,
                                          const SolverParams& params, std::string* error) {
  std::string e;
  if (!ocp.IsValid(&e) || !params.IsValid(&e)) {
    if (error) *error = e;
    return nullptr;
  }
  auto s = std::make_unique<IpoptSolver>(model, ocp, params);
  if (!s->init(error)) return nullptr;
  return s;
}

}  // namespace skid
