// SQP real-time iteration for the multiple-shooting NLP of ocp.hpp: Gauss-Newton Hessian from
// the residual Jacobians, exact A, B from Model::step, and a Riccati interior-point QP
// (rate_qp.hpp on the interior point of ipm.hpp; the tests check it against a generic dense-block
// version, tests/unit/rti_reference_qp.hpp).
//
// QP stages j = 0..N-1 carry the NLP stage j+1 with the previous control in the state:
//   s_j = [dx_{j+1}; du_j] (5),  v_j = du_{j+1} (2, j < N-1),
//   s_{j+1} = [A_{j+1} 0; 0 0] s_j + [B_{j+1}; I] v_j + [defect_{j+1}; 0].
// s_0 = 0: x_0, u_0 are fixed by the measurement and x_1 = F(x_0, u_0) is set exactly (a full
// Newton step on linear-in-x_1 constraints). The terminal residual r_N(x_N, u_{N-1}) is then a
// function of the QP state s_{N-1} alone, and the rate bound (u_{k+1} - u_k) / dt a stage
// constraint. The QP multipliers are kept, shifted with the plan and used as the interior
// point's warm start: the shifted multipliers are close to the next QP's, so a real-time QP takes
// a few interior-point iterations instead of a cold start's many (the count per cycle:
// docs/results.md, "Where the rti cycle goes"). All memory is sized in the
// constructor; solve() and shift() do not allocate (tests/unit/rti_alloc_test.cpp).
#include "skid/rti.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "solver/rti/rate_qp.hpp"

namespace skid {
namespace {

using Qp = rti::RateQp;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class RtiSolver final : public Solver {
 public:
  RtiSolver(const Model& model, const OcpParams& ocp, const SolverParams& params)
      : model_(model), ocp_(ocp), params_(params), n_(ocp.horizon),
        qp_(ocp.horizon - 1, ocp.stage_dt_s) {
    plan_.resize(n_);
    trial_.resize(n_);
    ref_.resize(n_);
    for (auto& lo : ref_.u_lo) lo = ocp.u_lower();
    xn_.resize(n_);
    A_.resize(n_);
    B_.resize(n_);
    r_.resize(n_ + 1);
    J_.resize(n_ + 1);
    w_stage_ = ocp.stage_weights();
    w_terminal_ = ocp.terminal_weights();
    qp_settings_.max_iter = params.rti.qp_max_iter;
    qp_settings_.tol = params.rti.qp_tol;
    // Warm start of the real-time step: multipliers floored at 1e-5, slacks at 1e-4, small
    // enough that the shifted solution stays close to the next one (a faster median step than
    // with 1e-3 / 1e-2, the same p99). The converged solve keeps the safer 1e-3 / 1e-2: with the
    // small floors a changing active set can stall the interior point at tight tolerances.
    qp_settings_.lam_min = 1e-5;
    qp_settings_.slack_min = 1e-4;
    qp_settings_converge_ = qp_settings_;
    qp_settings_converge_.lam_min = 1e-3;
    qp_settings_converge_.slack_min = 1e-2;
    qp_settings_converge_.tol = params.rti.qp_tol_init;
    // Default guess as the Ipopt backend: mid-range wheel speeds at the origin.
    for (auto& u : plan_.u) u = 0.5 * (ocp.u_min + ocp.u_max);
    qp_.x0().setZero();  // dx_1 = 0 (x_1 pinned), du_0 = 0 (u_0 measured)
    qp_.p0().setZero();
  }

  const char* name() const override { return "rti"; }
  const Plan& plan() const override { return plan_; }

  void reset(const Plan& guess) override {
    have_duals_ = false;
    for (int k = 0; k <= n_; ++k) {
      if (!guess.x.empty()) plan_.x[k] = guess.x[std::min<size_t>(k, guess.x.size() - 1)];
      if (k < n_ && !guess.u.empty()) plan_.u[k] = guess.u[std::min<size_t>(k, guess.u.size() - 1)];
    }
  }

  void shift(double shift_s) override {
    plan_.shift(shift_s, ocp_.stage_dt_s);
    if (!have_duals_ || !(shift_s > 0.0)) return;
    // QP multipliers move with the plan: linear interpolation at t_j + shift_s, tail held.
    const double f = std::min(shift_s / ocp_.stage_dt_s, 1.0);
    if (!std::isfinite(f)) return;
    for (int j = 0; j < n_ - 1; ++j) {
      Qp::Point& p = qp_.point(j);
      const Qp::Point& q = qp_.point(j + 1);
      p.pix = (1.0 - f) * p.pix + f * q.pix;
      p.pip = (1.0 - f) * p.pip + f * q.pip;
      p.lam = (1.0 - f) * p.lam + f * q.lam;
    }
  }

  SolveSummary solve(const OcpInput& in, bool converge) override {
    const auto t0 = std::chrono::steady_clock::now();
    SolveSummary sum;
    sum.status = SolveStatus::kFailed;
    if (!copy_input(in)) {
      sum.status = SolveStatus::kNonFinite;
      return finish(sum, t0);
    }
    if (!plan_.all_finite()) reset_to_measurement();
    const int budget = std::max(1, converge ? params_.common.max_iter_init : params_.common.max_iter);
    SolveStatus status = SolveStatus::kIterationLimit;
    int it = 0;
    for (; it < budget; ++it) {
      pin_initial_stage();
      linearize();
      fill_qp();
      rti::QpSettings& qs = converge ? qp_settings_converge_ : qp_settings_;
      qs.warm_start_duals = warm_duals_ && have_duals_;
      last_qp_ = qp_.solve(qs);
      sum.qp.iterations += last_qp_.iterations;
      have_duals_ = last_qp_.usable();
      if (!last_qp_.usable()) {
        status = last_qp_.status == rti::QpStatus::kNonFinite ? SolveStatus::kNonFinite
                                                               : SolveStatus::kFailed;
        ++it;
        break;
      }
      const double step = converge ? line_search() : 1.0;
      const double dz = apply_step(step);
      if (!plan_.all_finite()) {
        status = SolveStatus::kNonFinite;
        ++it;
        break;
      }
      // Converged: the step is negligible and the QP was solved (not only budget-limited).
      if (dz <= params_.common.tol && last_qp_.status == rti::QpStatus::kSolved) {
        status = SolveStatus::kConverged;
        ++it;
        break;
      }
    }
    sum.iterations = it;
    sum.qp.res_stationarity = last_qp_.res_stat;
    sum.qp.res_primal = std::max(last_qp_.res_dyn, last_qp_.res_ineq);
    sum.qp.mu = last_qp_.mu;
    pin_initial_stage();
    // Converged solves report the exact objective; a real-time step reports the Gauss-Newton
    // model's prediction at the new plan (exact for the linear residual rows; saves the 30
    // residual evaluations). The constraint violation is always evaluated exactly.
    const bool predicted = !converge && last_qp_.usable() &&
                           (status == SolveStatus::kIterationLimit || status == SolveStatus::kConverged);
    evaluate(predicted ? nullptr : &sum.objective, &sum.constraint_violation);
    if (predicted) sum.objective = predicted_objective();
    if (!std::isfinite(sum.objective) || !std::isfinite(sum.constraint_violation))
      status = SolveStatus::kNonFinite;
    sum.status = status;
    return finish(sum, t0);
  }

  const rti::QpInfo& last_qp() const { return last_qp_; }
  // For tuning experiments (this class is private to this file).
  rti::QpSettings& qp_settings() { return qp_settings_; }
  bool warm_duals_ = true;  // warm-start the QP multipliers (shifted) in every SQP iteration

 private:
  SolveSummary finish(SolveSummary sum, std::chrono::steady_clock::time_point t0) const {
    sum.solve_time_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    return sum;
  }

  // Copies the input (a shorter window holds its last stage); false on non-finite data.
  bool copy_input(const OcpInput& in) {
    const ReferenceWindow& r = in.ref;
    if (r.pose.empty() || r.rate.empty() || r.u_ff.empty()) return false;
    x0_ = in.x0;
    u0_ = in.u0;
    model_.set_slip(in.slip);
    x1_valid_ = false;
    bool ok = x0_.allFinite() && u0_.allFinite();
    for (int k = 0; k <= n_; ++k) {
      ref_.pose[k] = r.pose[std::min<size_t>(k, r.pose.size() - 1)];
      ref_.rate[k] = r.rate[std::min<size_t>(k, r.rate.size() - 1)];
      ref_.u_ff[k] = r.u_ff[std::min<size_t>(k, r.u_ff.size() - 1)];
      ok = ok && ref_.pose[k].allFinite() && ref_.rate[k].allFinite() && ref_.u_ff[k].allFinite();
      // The stage's lower wheel bound (skid/wheel_floor.hpp), from here on in ref_.u_lo.
      ref_.u_lo[k] = ocp_.stage_lower(r.u_lo.empty() ? WheelSpeeds::Constant(kNaN)
                                                     : r.u_lo[std::min<size_t>(k, r.u_lo.size() - 1)]);
    }
    return ok;
  }

  void reset_to_measurement() {
    for (int k = 0; k < n_; ++k) plan_.u[k] = u0_;
    plan_.x[0] = x0_;
    for (int k = 0; k < n_; ++k)
      plan_.x[k + 1] = model_.step(ocp_.integrator, plan_.x[k], plan_.u[k], ocp_.stage_dt_s);
  }

  // x_1 = F(x_0, u_0) is computed once per solve (x_0, u_0 do not change within it).
  void pin_initial_stage() {
    plan_.x[0] = x0_;
    plan_.u[0] = u0_;
    if (!x1_valid_) {
      x1_ = model_.step(ocp_.integrator, x0_, u0_, ocp_.stage_dt_s);
      x1_valid_ = true;
    }
    plan_.x[1] = x1_;
  }

  WheelSpeeds u_ref(int k) const {
    return ocp_.effort == EffortTerm::kDeviation ? ref_.u_ff[k] : WheelSpeeds::Zero();
  }

  // Dynamics Jacobians and residual Jacobians at the current plan (stages 1..N).
  void linearize() {
    for (int k = 1; k < n_; ++k)
      model_.stage(ocp_.integrator, plan_.x[k], plan_.u[k], ocp_.stage_dt_s, ref_.pose[k],
                   ref_.rate[k], u_ref(k), w_stage_, &xn_[k], &A_[k], &B_[k], &r_[k], &J_[k]);
    model_.residual(plan_.x[n_], plan_.u[n_ - 1], ref_.pose[n_], ref_.rate[n_],
                    WheelSpeeds::Zero(), w_terminal_, &r_[n_], &J_[n_]);
  }

  void fill_qp() {
    for (int j = 0; j < n_; ++j) {
      const int k = j + 1;  // NLP stage
      Qp::Stage& s = qp_.stage(j);
      const ResidualJac& J = J_[k];
      if (j < n_ - 1) {
        s.A = A_[k];
        s.B = B_[k];
        s.b = xn_[k] - plan_.x[k + 1];
        const auto Jx = J.leftCols<3>();
        const auto Ju = J.rightCols<2>();
        s.Qx.noalias() = Jx.transpose() * Jx;
        s.S.noalias() = Ju.transpose() * Jx;
        s.R.noalias() = Ju.transpose() * Ju;
        s.qx.noalias() = Jx.transpose() * r_[k];
        s.r.noalias() = Ju.transpose() * r_[k];
        s.u_lo = ref_.u_lo[k] - plan_.u[k];
        s.u_hi = ocp_.u_max - plan_.u[k];
        const Vec2 rate = (plan_.u[k] - plan_.u[k - 1]) / ocp_.stage_dt_s;
        s.rate_lo = ocp_.du_min - rate;
        s.rate_hi = ocp_.du_max - rate;
      } else {
        // Terminal: residual over [x_N; u_{N-1}] = the whole QP state.
        qp_.terminal_Q().noalias() = J.transpose() * J;
        qp_.terminal_q().noalias() = J.transpose() * r_[k];
      }
      s.x_lo = ocp_.x_min - plan_.x[k];
      s.x_hi = ocp_.x_max - plan_.x[k];
    }
  }

  // Merit: cost + rho * sum |defect|_1 (bounds and rate constraints are linear and hold along
  // the step when they hold at both ends).
  double merit(const Plan& p, double rho) const {
    double c = 0.0, defect = 0.0;
    Residual r;
    for (int k = 1; k < n_; ++k) {
      model_.residual(p.x[k], p.u[k], ref_.pose[k], ref_.rate[k], u_ref(k), w_stage_, &r, nullptr);
      c += 0.5 * r.squaredNorm();
      defect += (model_.step(ocp_.integrator, p.x[k], p.u[k], ocp_.stage_dt_s) - p.x[k + 1])
                    .lpNorm<1>();
    }
    model_.residual(p.x[n_], p.u[n_ - 1], ref_.pose[n_], ref_.rate[n_], WheelSpeeds::Zero(),
                    w_terminal_, &r, nullptr);
    c += 0.5 * r.squaredNorm();
    return c + rho * defect;
  }

  void make_trial(double a) {
    for (int k = 0; k <= n_; ++k) {
      trial_.x[k] = plan_.x[k];
      if (k < n_) trial_.u[k] = plan_.u[k];
    }
    for (int j = 0; j < n_; ++j) {
      trial_.x[j + 1] += a * qp_.point(j).x;
      if (j < n_ - 1) trial_.u[j + 1] += a * qp_.point(j).u;
    }
  }

  // Backtracking on the merit function (for the converged initial solve from a rough guess).
  double line_search() {
    double rho = 1.0;
    for (int j = 1; j < n_; ++j) rho = std::max(rho, 2.0 * qp_.point(j).pix.lpNorm<Eigen::Infinity>());
    const double phi0 = merit(plan_, rho);
    double a = 1.0;
    for (int i = 0; i < 20; ++i, a *= 0.5) {
      make_trial(a);
      if (merit(trial_, rho) <= phi0) return a;
    }
    return a;
  }

  // Applies the QP step scaled by a; returns the inf-norm of the applied step.
  double apply_step(double a) {
    double dz = 0.0;
    for (int j = 0; j < n_; ++j) {
      const Vec3 dx = a * qp_.point(j).x;
      plan_.x[j + 1] += dx;
      dz = std::max(dz, dx.lpNorm<Eigen::Infinity>());
      if (j < n_ - 1) {
        const Vec2 du = a * qp_.point(j).u;
        // The interior point keeps the bounds; the clamp only removes rounding.
        plan_.u[j + 1] = (plan_.u[j + 1] + du).cwiseMax(ref_.u_lo[j + 1]).cwiseMin(ocp_.u_max);
        dz = std::max(dz, du.lpNorm<Eigen::Infinity>());
      }
    }
    return dz;
  }

  // Gauss-Newton model of the objective after the full QP step: 1/2 sum |r_k + J_k dz_k|^2 at
  // the linearisation point (r_, J_ from linearize()).
  double predicted_objective() const {
    double c = 0.0;
    for (int j = 0; j < n_; ++j) {
      const Qp::Point& p = qp_.point(j);
      Eigen::Matrix<double, 5, 1> dz;
      dz << p.x, (j < n_ - 1 ? p.u : p.p);  // terminal: over [x_N; u_{N-1}]
      c += 0.5 * (r_[j + 1] + J_[j + 1] * dz).squaredNorm();
    }
    return c;
  }

  // Objective (if asked) and max constraint violation (bounds, rate in rad/s^2, continuity)
  // of plan_. Stage 0 has no defect: x_1 = F(x_0, u_0) is pinned.
  void evaluate(double* objective, double* violation) const {
    double c = 0.0, v = 0.0;
    Residual r;
    for (int k = 0; k < n_; ++k) {
      if (k >= 1) {
        if (objective) {
          model_.residual(plan_.x[k], plan_.u[k], ref_.pose[k], ref_.rate[k], u_ref(k), w_stage_,
                          &r, nullptr);
          c += 0.5 * r.squaredNorm();
        }
        v = std::max(v, (plan_.u[k] - ocp_.u_max).maxCoeff());
        v = std::max(v, (ref_.u_lo[k] - plan_.u[k]).maxCoeff());
        const Pose xn = model_.step(ocp_.integrator, plan_.x[k], plan_.u[k], ocp_.stage_dt_s);
        v = std::max(v, (xn - plan_.x[k + 1]).lpNorm<Eigen::Infinity>());
      }
      if (k + 1 < n_) {
        const Vec2 rate = (plan_.u[k + 1] - plan_.u[k]) / ocp_.stage_dt_s;
        v = std::max(v, (rate - ocp_.du_max).maxCoeff());
        v = std::max(v, (ocp_.du_min - rate).maxCoeff());
      }
      v = std::max(v, (plan_.x[k + 1] - ocp_.x_max).maxCoeff());
      v = std::max(v, (ocp_.x_min - plan_.x[k + 1]).maxCoeff());
    }
    if (objective) {
      model_.residual(plan_.x[n_], plan_.u[n_ - 1], ref_.pose[n_], ref_.rate[n_],
                      WheelSpeeds::Zero(), w_terminal_, &r, nullptr);
      c += 0.5 * r.squaredNorm();
      *objective = c;
    }
    *violation = std::max(v, 0.0);
  }

  Model model_;  // by value: a temporary passed to make_solver must not dangle
  OcpParams ocp_;
  SolverParams params_;
  int n_;
  Qp qp_;
  rti::QpSettings qp_settings_, qp_settings_converge_;
  rti::QpInfo last_qp_;
  bool have_duals_ = false;  // qp_ holds the multipliers of a usable QP (warm start)
  Plan plan_, trial_;
  ReferenceWindow ref_;
  Pose x0_ = Pose::Zero();
  Pose x1_ = Pose::Zero();  // F(x0_, u0_), valid when x1_valid_
  bool x1_valid_ = false;
  WheelSpeeds u0_ = WheelSpeeds::Zero();
  std::vector<Pose> xn_;
  std::vector<Mat33> A_;
  std::vector<Mat32> B_;
  std::vector<Residual> r_;
  std::vector<ResidualJac> J_;
  ResidualWeights w_stage_, w_terminal_;
};

}  // namespace

std::unique_ptr<Solver> make_rti_solver(const Model& model, const OcpParams& ocp,
                                        const SolverParams& params, std::string* error) {
  if (!ocp.IsValid(error)) return nullptr;
  if (!params.IsValid(error)) return nullptr;  // includes qp_max_iter, qp_tol, qp_tol_init
  return std::make_unique<RtiSolver>(model, ocp, params);
}

}  // namespace skid
