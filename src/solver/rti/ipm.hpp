// Private to the rti backend: the structure-independent part of the primal-dual interior-point
// QP solver (Mehrotra predictor-corrector), for every QP structure of the backend (rate_qp.hpp;
// the tests' dense reference keeps its own loop, see tests/unit/rti_reference_qp.hpp). A structure
// owns its data, iterate and factorisation and supplies only
//   int stages() const;                         number of stages (the iterate is stage-wise)
//   int active() const;                         number of inequalities present (for mu)
//   void initialize(const QpSettings&);         start point (cold or warm)
//   void residuals(IpmResiduals*);              KKT residuals at the iterate, 1 / t, 1 / lambda
//   bool infeasible() const;                    infeasible by inspection (crossed bounds)
//   bool factorize(const QpSettings&);          barrier-augmented factorisation
//   bool direction(double sigma_mu, bool corrector);  Newton direction (false: not finite)
//   for_each_ineq(k, f): f(lam, t, dlam, dt, mask, inv_t, inv_lam) for the stage's inequality
//     vectors (mask 1 where present, 0 elsewhere; the inverses masked the same way);
//   for_each_primal(k, f): f(v, dv, best) for the stage's primal and equality-multiplier vectors
//     (the result of the QP) with the direction and the best iterate's copy.
// The core adds the iteration, the corrector target, best-iterate tracking, the step length
// (fraction to the boundary), mu and its affine prediction, and the step. Nothing allocates.
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>

namespace skid::rti {

struct QpSettings {
  int max_iter = 30;
  double tol = 1e-8;            // on residuals (inf-norm; stationarity times max(1, |lambda|))
                                // and on the mean complementarity
  double mu0 = 1.0;             // cold start: initial complementarity lambda * t
  double slack_min = 1e-2;      // cold start: slacks at least this far from zero
  double step_fraction = 0.995; // fraction to the boundary
  double reg = 1e-10;           // added to the reduced input Hessian (keeps the LLT defined)
  bool warm_start_primal = false;  // start from the stored primal (else zero u, simulated x)
  bool warm_start_duals = false;   // start from the stored multipliers (else 0 and mu0 / t)
  double lam_min = 1e-2;           // warm start: multipliers at least this
  double feas_tol = 1e-8;       // inequality (slack) residual: bounds hold to this even when
                                // tol is loose (a real-time step may stop at mu ~ 1e-4)
  double usable_merit = 1e-6;   // a factorisation failure with a best iterate this good is usable

  // Complementarity target of the corrector: sigma mu, but not below a tenth of the tolerance.
  // Driving mu far below tol only makes lambda / t extreme and the recursion inaccurate (seen as
  // stationarity rising again at mu ~ 1e-13) and costs iterations.
  double corrector_target(double sigma, double mu) const {
    return std::max(std::min(sigma, 1.0) * mu, 0.1 * tol);
  }
};

enum class QpStatus { kSolved, kIterationLimit, kInfeasible, kNonFinite, kFactorizationFailed };
inline const char* to_string(QpStatus s) {
  switch (s) {
    case QpStatus::kSolved: return "solved";
    case QpStatus::kIterationLimit: return "iteration-limit";
    case QpStatus::kInfeasible: return "infeasible";
    case QpStatus::kNonFinite: return "non-finite";
    case QpStatus::kFactorizationFailed: return "factorization-failed";
  }
  return "?";
}

struct QpInfo {
  QpStatus status = QpStatus::kNonFinite;
  int iterations = 0;
  double res_stat = 0.0;  // stationarity, inf-norm
  double res_dyn = 0.0;   // dynamics, inf-norm
  double res_ineq = 0.0;  // inequality (slack) residual, inf-norm
  double mu = 0.0;        // mean complementarity
  bool usable() const { return status == QpStatus::kSolved || status == QpStatus::kIterationLimit; }
};

// What a structure's residuals() reports (inf-norms).
struct IpmResiduals {
  double stat = 0.0, dyn = 0.0, ineq = 0.0;
};

namespace ipm {

// Mean complementarity and the largest multiplier at the iterate (a = 0) or after a step a.
template <class S>
double mean_complementarity(S& s, double a, double* max_lam = nullptr) {
  double comp = 0.0, lmax = 0.0;
  for (int k = 0; k < s.stages(); ++k) {
    double stage = 0.0;  // summed per stage first (a structure may hand over several vectors)
    s.for_each_ineq(k, [&](auto&& lam, auto&& t, auto&& dlam, auto&& dt, auto&& m, auto&&, auto&&) {
      if (a == 0.0) {
        stage += lam.dot(t.cwiseProduct(m));
        lmax = std::max(lmax, lam.maxCoeff());
      } else {
        stage += (lam + a * dlam).dot((t + a * dt).cwiseProduct(m));
      }
    });
    comp += stage;
  }
  if (max_lam) *max_lam = lmax;
  return s.active() > 0 ? comp / s.active() : 0.0;
}

// Largest step in (0, a_max] that keeps slacks and multipliers non-negative: from the largest
// shrink rate -dt / t, -dlam / lam, via the masked reciprocals (no divisions).
template <class S>
double step_to_boundary(S& s, double a_max) {
  double shrink = 0.0;
  for (int k = 0; k < s.stages(); ++k)
    s.for_each_ineq(k, [&](auto&&, auto&&, auto&& dlam, auto&& dt, auto&&, auto&& it, auto&& il) {
      shrink = std::max(shrink, (-dt.cwiseProduct(it)).cwiseMax(-dlam.cwiseProduct(il)).maxCoeff());
    });
  return shrink * a_max > 1.0 ? 1.0 / shrink : a_max;
}

template <class S>
void take_step(S& s, double a) {
  for (int k = 0; k < s.stages(); ++k) {
    s.for_each_primal(k, [a](auto&& v, auto&& dv, auto&&) { v += a * dv; });
    s.for_each_ineq(k, [a](auto&& lam, auto&& t, auto&& dlam, auto&& dt, auto&&, auto&&, auto&&) {
      t += a * dt;
      lam += a * dlam;
    });
  }
}

template <class S>
void save_best(S& s) {
  for (int k = 0; k < s.stages(); ++k)
    s.for_each_primal(k, [](auto&& v, auto&&, auto&& best) { best = v; });
}

template <class S>
void restore_best(S& s) {
  for (int k = 0; k < s.stages(); ++k)
    s.for_each_primal(k, [](auto&& v, auto&&, auto&& best) { v = best; });
}

}  // namespace ipm

// Mehrotra predictor-corrector on structure s. Not solved: the best iterate seen (by the merit
// max(residuals, mu)) is handed back, flagged by the status.
template <class S>
QpInfo ipm_solve(S& s, const QpSettings& st) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  QpInfo info, best_info;
  s.initialize(st);
  double best_merit = kInf;
  for (int iter = 0;; ++iter) {
    IpmResiduals r;
    s.residuals(&r);
    double max_lam = 0.0;
    const double mu = ipm::mean_complementarity(s, 0.0, &max_lam);
    info.iterations = iter;
    info.res_stat = r.stat; info.res_dyn = r.dyn; info.res_ineq = r.ineq; info.mu = mu;
    const double merit = std::max(std::max(r.stat, r.dyn), std::max(r.ineq, mu));
    if (!std::isfinite(merit)) { info.status = QpStatus::kNonFinite; break; }
    if (merit < best_merit) {
      best_merit = merit;
      best_info = info;
      ipm::save_best(s);
    }
    // Stationarity relative to the multipliers' size (its rounding floor grows with them).
    const double tol_stat = st.tol * std::max(1.0, max_lam);
    if (r.stat <= tol_stat && r.dyn <= st.tol && r.ineq <= std::min(st.tol, st.feas_tol) &&
        mu <= st.tol) {
      info.status = QpStatus::kSolved;
      return info;
    }
    if (iter >= st.max_iter) { info.status = QpStatus::kIterationLimit; break; }
    if (s.infeasible() || max_lam > 1e14) { info.status = QpStatus::kInfeasible; break; }
    if (!s.factorize(st)) { info.status = QpStatus::kFactorizationFailed; break; }
    // Predictor (affine scaling): r_c = lambda t.
    if (!s.direction(0.0, false)) { info.status = QpStatus::kNonFinite; break; }
    const double a_aff = ipm::step_to_boundary(s, 1.0);
    const double ratio = mu > 0.0 ? ipm::mean_complementarity(s, a_aff) / mu : 0.0;
    const double sigma = ratio * ratio * ratio;
    // Corrector: r_c = lambda t + dlam_aff dt_aff - sigma mu.
    if (!s.direction(st.corrector_target(sigma, mu), true)) {
      info.status = QpStatus::kNonFinite;
      break;
    }
    const double a_max = ipm::step_to_boundary(s, 1.0 / st.step_fraction);
    ipm::take_step(s, std::min(1.0, st.step_fraction * a_max));
  }
  // Ill-conditioning near the solution (lambda / t ~ 1e16) can break the factorisation: an
  // already accurate best iterate is then as good as the budget allows.
  if (info.status == QpStatus::kFactorizationFailed && best_merit <= st.usable_merit)
    info.status = QpStatus::kIterationLimit;
  if (info.status == QpStatus::kIterationLimit || info.status == QpStatus::kInfeasible) {
    ipm::restore_best(s);
    const QpStatus status = info.status;
    const int iterations = info.iterations;
    info = best_info;
    info.status = status;
    info.iterations = iterations;
  }
  return info;
}

}  // namespace skid::rti
