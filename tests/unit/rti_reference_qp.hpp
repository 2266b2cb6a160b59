// The tests' reference for the rti backend's QP (src/solver/rti/rate_qp.hpp): a generic stage-wise
// convex QP with dense blocks solved by a primal-dual interior-point method (Mehrotra
// predictor-corrector) whose Newton systems are solved by a Riccati recursion. It keeps its own
// interior-point loop, not ipm.hpp's: the comparison with rate_qp.hpp at tol 1e-10 depends on the
// rounding of both, and any change of this loop's arithmetic (step ratios, sigma, sums) moves one
// of the 200 random cases past its stopping test (seen: du 1e-5 on trial 48 or 54).
//
//   min  sum_{k=0}^{M} 1/2 [x;u]' [Q S'; S R] [x;u] + q'x + r'u      (no u_M)
//   s.t. x_0 = x0 (given),  x_{k+1} = A_k x_k + B_k u_k + b_k        (k = 0..M-1)
//        x_lo <= x_k <= x_hi (k >= 1),  u_lo <= u_k <= u_hi,
//        g_lo <= D_k x_k + E_k u_k <= g_hi                          (E_M ignored)
// Infinite bounds mean "no constraint". Sizes NX, NU, NG are compile-time; the horizon M is a
// run-time value fixed at construction, when all memory is allocated: solve() does not allocate.
#pragma once
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "solver/rti/ipm.hpp"  // QpSettings, QpStatus, QpInfo

namespace skid::rti {

template <int NX, int NU, int NG>
class RiccatiQp {
 public:
  static constexpr int NZ = NX + NU;
  static constexpr int NI = NX + NU + NG;  // constrained quantities c = [x; u; D x + E u]
  using VX = Eigen::Matrix<double, NX, 1>;
  using VU = Eigen::Matrix<double, NU, 1>;
  using VG = Eigen::Matrix<double, NG, 1>;
  using VI = Eigen::Matrix<double, NI, 1>;
  using MXX = Eigen::Matrix<double, NX, NX>;
  using MXU = Eigen::Matrix<double, NX, NU>;
  using MUX = Eigen::Matrix<double, NU, NX>;
  using MUU = Eigen::Matrix<double, NU, NU>;
  using MGX = Eigen::Matrix<double, NG, NX>;
  using MGU = Eigen::Matrix<double, NG, NU>;
  using MZZ = Eigen::Matrix<double, NZ, NZ>;
  using MXZ = Eigen::Matrix<double, NX, NZ>;
  using MGZ = Eigen::Matrix<double, NG, NZ>;
  using VZ = Eigen::Matrix<double, NZ, 1>;

  struct Stage {
    MXX A = MXX::Zero(); MXU B = MXU::Zero(); VX b = VX::Zero();
    MXX Q = MXX::Zero(); MUX S = MUX::Zero(); MUU R = MUU::Zero();
    VX q = VX::Zero(); VU r = VU::Zero();
    VX x_lo = VX::Constant(-kInf), x_hi = VX::Constant(kInf);
    VU u_lo = VU::Constant(-kInf), u_hi = VU::Constant(kInf);
    MGX D = MGX::Zero(); MGU E = MGU::Zero();
    VG g_lo = VG::Constant(-kInf), g_hi = VG::Constant(kInf);
  };

  // Primal-dual iterate of one stage.
  struct Point {
    VX x = VX::Zero(); VU u = VU::Zero();
    VX pi = VX::Zero();  // multiplier of the dynamics x_k = A x_{k-1} + ... (k >= 1)
    VI lam_lo = VI::Zero(), lam_hi = VI::Zero();  // inequality multipliers (>= 0)
    VI t_lo = VI::Ones(), t_hi = VI::Ones();      // slacks (> 0)
  };

  static constexpr double kInf = std::numeric_limits<double>::infinity();

  explicit RiccatiQp(int horizon)
      : m_(horizon), data_(horizon + 1), pt_(horizon + 1), dir_(horizon + 1), best_(horizon + 1),
        work_(horizon + 1) {}

  int horizon() const { return m_; }
  Stage& stage(int k) { return data_[k]; }
  const Stage& stage(int k) const { return data_[k]; }
  VX& x0() { return x0_; }
  const Point& point(int k) const { return pt_[k]; }
  Point& point(int k) { return pt_[k]; }  // for warm starts
  double objective() const {
    double f = 0.0;
    for (int k = 0; k <= m_; ++k) {
      const Stage& d = data_[k];
      const Point& p = pt_[k];
      f += 0.5 * p.x.dot(d.Q * p.x) + d.q.dot(p.x);
      if (k < m_) f += 0.5 * p.u.dot(d.R * p.u) + p.u.dot(d.S * p.x) + d.r.dot(p.u);
    }
    return f;
  }

  QpInfo solve(const QpSettings& s) {
    QpInfo info;
    setup_masks();
    initialize(s);
    double best_merit = kInf;
    int iter = 0;
    for (;; ++iter) {
      residuals();
      info.iterations = iter;
      info.res_stat = res_stat_; info.res_dyn = res_dyn_; info.res_ineq = res_ineq_; info.mu = mu_;
      const double merit = std::max(std::max(res_stat_, res_dyn_), std::max(res_ineq_, mu_));
      if (!std::isfinite(merit)) { info.status = QpStatus::kNonFinite; break; }
      if (merit < best_merit) {
        best_merit = merit;
        best_info_ = info;
        for (int k = 0; k <= m_; ++k) best_[k] = {pt_[k].x, pt_[k].u, pt_[k].pi};
      }
      // Stationarity relative to the multipliers' size (its rounding floor grows with them).
      const double tol_stat = s.tol * std::max(1.0, max_lam_);
      if (res_stat_ <= tol_stat && res_dyn_ <= s.tol && res_ineq_ <= std::min(s.tol, s.feas_tol) &&
          mu_ <= s.tol) {
        info.status = QpStatus::kSolved;
        return info;
      }
      if (iter >= s.max_iter) { info.status = QpStatus::kIterationLimit; break; }
      if (max_lam_ > 1e14) { info.status = QpStatus::kInfeasible; break; }
      if (!factorize(s)) { info.status = QpStatus::kFactorizationFailed; break; }
      // Predictor (affine scaling): r_c = lambda t.
      const double a_aff = solve_direction(0.0, false, 1.0);
      if (a_aff < 0.0) { info.status = QpStatus::kNonFinite; break; }
      const double sigma = mu_ > 0.0 ? std::pow(mu_affine(a_aff) / mu_, 3) : 0.0;
      // Corrector: r_c = lambda t + dlam_aff dt_aff - sigma mu.
      const double a_max = solve_direction(s.corrector_target(sigma, mu_), true, 1.0 / s.step_fraction);
      if (a_max < 0.0) { info.status = QpStatus::kNonFinite; break; }
      const double a = std::min(1.0, s.step_fraction * a_max);
      take_step(a);
    }
    // Ill-conditioning near the solution (lambda / t ~ 1e16) can break the factorisation: an
    // already accurate best iterate is then as good as the budget allows.
    if (info.status == QpStatus::kFactorizationFailed && best_merit <= s.usable_merit)
      info.status = QpStatus::kIterationLimit;
    // Not solved: hand back the best iterate seen, flagged by the status.
    if (info.status == QpStatus::kIterationLimit || info.status == QpStatus::kInfeasible) {
      for (int k = 0; k <= m_; ++k) {  // primal and dynamics multipliers (the result)
        pt_[k].x = best_[k].x;
        pt_[k].u = best_[k].u;
        pt_[k].pi = best_[k].pi;
      }
      const QpStatus st = info.status;
      const int it = info.iterations;
      info = best_info_;
      info.status = st;
      info.iterations = it;
    }
    return info;
  }

 private:
  struct Work {
    VI m_lo, m_hi, lo, hi;       // masks (1 = bound present) and finite bound values
    MZZ H;                       // [R S; S' Q] in the order [u; x]
    MXZ BA;                      // [B A]
    MGZ DE;                      // [E D]
    VZ g;                        // [r; q]
    VI rg_lo, rg_hi;             // slack residuals c - lo - t, hi - c - t
    VI rc_lo, rc_hi;             // complementarity right-hand sides
    VI it_lo, it_hi;             // 1 / t (masked)
    VZ rz; VX rb;                // stationarity [u; x], dynamics residual into stage k+1
    MXX Lp;                      // P = Lp Lp' (cost-to-go Hessian), lower triangular
    MUU Luu; MXU Lxu;            // blocks of the stage Cholesky factor
    VX p; VU kff;                // cost-to-go gradient, feed-forward
  };

  void setup_masks() {
    m_active_ = 0;
    for (int k = 0; k <= m_; ++k) {
      const Stage& d = data_[k];
      Work& w = work_[k];
      VI lo, hi;
      lo << d.x_lo, d.u_lo, d.g_lo;
      hi << d.x_hi, d.u_hi, d.g_hi;
      for (int i = 0; i < NI; ++i) {
        bool valid = true;
        if (k == 0 && i < NX) valid = false;            // x_0 is fixed
        if (k == m_ && i >= NX && i < NZ) valid = false;  // no u_M
        const bool flo = valid && std::isfinite(lo[i]) && std::abs(lo[i]) < 1e20;
        const bool fhi = valid && std::isfinite(hi[i]) && std::abs(hi[i]) < 1e20;
        w.m_lo[i] = flo ? 1.0 : 0.0;
        w.m_hi[i] = fhi ? 1.0 : 0.0;
        w.lo[i] = flo ? lo[i] : 0.0;
        w.hi[i] = fhi ? hi[i] : 0.0;
        m_active_ += int(flo) + int(fhi);
      }
      // Stage matrices in the order z = [u; x] used by the factorisation.
      w.H.setZero();
      w.H.template bottomRightCorner<NX, NX>() = d.Q;
      w.g.template tail<NX>() = d.q;
      w.DE.template rightCols<NX>() = d.D;
      if (k < m_) {
        w.H.template topLeftCorner<NU, NU>() = d.R;
        w.H.template topRightCorner<NU, NX>() = d.S;
        w.H.template bottomLeftCorner<NX, NU>() = d.S.transpose();
        w.g.template head<NU>() = d.r;
        w.BA.template leftCols<NU>() = d.B;
        w.BA.template rightCols<NX>() = d.A;
        w.DE.template leftCols<NU>() = d.E;
      } else {
        w.g.template head<NU>().setZero();
        w.BA.setZero();
        w.DE.template leftCols<NU>().setZero();
      }
    }
  }

  // c = [x; u; D x + E u] from z = [u; x] (u_M = 0).
  VI constraint_value_z(const Work& w, const VZ& z) const {
    VI c;
    c.template head<NX>() = z.template tail<NX>();
    c.template segment<NU>(NX) = z.template head<NU>();
    c.template tail<NG>().noalias() = w.DE * z;
    return c;
  }
  static VZ zvec(const VU& u, const VX& x) {
    VZ z;
    z.template head<NU>() = u;
    z.template tail<NX>() = x;
    return z;
  }

  VI constraint_value(int k, const VX& x, const VU& u) const {
    const Stage& d = data_[k];
    VI c;
    if (k < m_) {
      c << x, u, d.D * x + d.E * u;
    } else {
      c << x, VU::Zero(), d.D * x;
    }
    return c;
  }

  void initialize(const QpSettings& s) {
    pt_[0].x = x0_;
    if (!s.warm_start_primal) {
      // Primal: zero inputs, states by forward simulation (dynamics hold from the start).
      for (int k = 0; k <= m_; ++k) {
        Point& p = pt_[k];
        p.u.setZero();
        if (!s.warm_start_duals) p.pi.setZero();
        if (k < m_) pt_[k + 1].x = data_[k].A * p.x + data_[k].B * p.u + data_[k].b;
      }
    } else if (!s.warm_start_duals) {
      for (int k = 0; k <= m_; ++k) pt_[k].pi.setZero();
    }
    // Slacks: the constraint values at the initial primal, at least slack_min. Multipliers:
    // mu0 / t (cold) or the stored ones, at least lam_min (warm).
    for (int k = 0; k <= m_; ++k) {
      Point& p = pt_[k];
      const Work& w = work_[k];
      const VI c = constraint_value(k, p.x, p.u);
      for (int i = 0; i < NI; ++i) {
        p.t_lo[i] = w.m_lo[i] > 0 ? std::max(c[i] - w.lo[i], s.slack_min) : 1.0;
        p.t_hi[i] = w.m_hi[i] > 0 ? std::max(w.hi[i] - c[i], s.slack_min) : 1.0;
        if (s.warm_start_duals) {
          p.lam_lo[i] = w.m_lo[i] * std::max(p.lam_lo[i], s.lam_min);
          p.lam_hi[i] = w.m_hi[i] * std::max(p.lam_hi[i], s.lam_min);
        } else {
          p.lam_lo[i] = w.m_lo[i] * s.mu0 / p.t_lo[i];
          p.lam_hi[i] = w.m_hi[i] * s.mu0 / p.t_hi[i];
        }
      }
    }
  }

  // Residuals of the KKT conditions at the current point, mu, and 1 / t.
  void residuals() {
    res_stat_ = res_dyn_ = res_ineq_ = 0.0;
    double comp = 0.0;
    max_lam_ = 0.0;
    for (int k = 0; k <= m_; ++k) {
      const Point& p = pt_[k];
      Work& w = work_[k];
      const VZ z = zvec(p.u, p.x);
      const VI c = constraint_value_z(w, z);
      w.rg_lo = w.m_lo.cwiseProduct(c - w.lo - p.t_lo);
      w.rg_hi = w.m_hi.cwiseProduct(w.hi - c - p.t_hi);
      w.it_lo = w.m_lo.cwiseQuotient(p.t_lo);
      w.it_hi = w.m_hi.cwiseQuotient(p.t_hi);
      const VI dl = p.lam_lo - p.lam_hi;  // G' lambda = Cz' (lam_lo - lam_hi)
      w.rz.noalias() = w.H * z;
      w.rz += w.g;
      w.rz.template head<NU>() -= dl.template segment<NU>(NX);
      w.rz.template tail<NX>() -= dl.template head<NX>();
      w.rz.noalias() -= w.DE.transpose() * dl.template tail<NG>();
      if (k < m_) {
        w.rz.noalias() += w.BA.transpose() * pt_[k + 1].pi;
        w.rb.noalias() = w.BA * z;
        w.rb += data_[k].b - pt_[k + 1].x;
        res_dyn_ = std::max(res_dyn_, w.rb.cwiseAbs().maxCoeff());
        res_stat_ = std::max(res_stat_, w.rz.template head<NU>().cwiseAbs().maxCoeff());
      } else {
        w.rz.template head<NU>().setZero();
        w.rb.setZero();
      }
      if (k > 0) {
        w.rz.template tail<NX>() -= p.pi;
        res_stat_ = std::max(res_stat_, w.rz.template tail<NX>().cwiseAbs().maxCoeff());
      } else {
        w.rz.template tail<NX>().setZero();
      }
      res_ineq_ = std::max(res_ineq_, std::max(w.rg_lo.cwiseAbs().maxCoeff(), w.rg_hi.cwiseAbs().maxCoeff()));
      comp += p.lam_lo.dot(p.t_lo.cwiseProduct(w.m_lo)) + p.lam_hi.dot(p.t_hi.cwiseProduct(w.m_hi));
      max_lam_ = std::max(max_lam_, std::max(p.lam_lo.maxCoeff(), p.lam_hi.maxCoeff()));
    }
    mu_ = m_active_ > 0 ? comp / m_active_ : 0.0;
  }

  // Barrier-augmented Hessians and the Riccati factorisation (once per IP iteration), in the
  // square-root form: P_k = Lp Lp', and the Cholesky factor of the whole stage matrix
  //   [R + B'PB, S + B'PA; (.)', Q + A'PA] = L L',  L = [Luu 0; Lxu Lxx],  Lp_k = Lxx,
  // so P stays positive semidefinite in rounding even with barrier weights near 1e16.
  // Only lower triangles are formed.
  bool factorize(const QpSettings& s) {
    for (int k = m_; k >= 0; --k) {
      const Point& p = pt_[k];
      Work& w = work_[k];
      const VI wv = p.lam_lo.cwiseProduct(w.it_lo) + p.lam_hi.cwiseProduct(w.it_hi);
      MZZ M = w.H;
      for (int i = 0; i < NU; ++i) M(i, i) += wv[NX + i] + s.reg;
      for (int i = 0; i < NX; ++i) M(NU + i, NU + i) += wv[i] + s.reg;
      for (int g = 0; g < NG; ++g) {
        const double wg = wv[NZ + g];
        if (wg == 0.0) continue;
        for (int j = 0; j < NZ; ++j) {
          const double a = wg * w.DE(g, j);
          for (int i = j; i < NZ; ++i) M(i, j) += a * w.DE(g, i);
        }
      }
      if (k == m_) {
        MXX Mx = M.template bottomRightCorner<NX, NX>();
        if (!cholesky_lower(&Mx)) return false;
        w.Lp = Mx;
        continue;
      }
      // T = Lp' [B A] (Lp lower triangular), M += T' T.
      const MXX& Lp = work_[k + 1].Lp;
      Eigen::Matrix<double, NX, NZ> T;
      const int ncols = k == 0 ? NU : NZ;  // x_0 fixed: only the [u] block is needed at k = 0
      for (int j = 0; j < ncols; ++j)
        for (int i = 0; i < NX; ++i) {
          double a = 0.0;
          for (int r = i; r < NX; ++r) a += Lp(r, i) * w.BA(r, j);
          T(i, j) = a;
        }
      for (int j = 0; j < ncols; ++j)
        for (int i = j; i < ncols; ++i) {
          double a = 0.0;
          for (int r = 0; r < NX; ++r) a += T(r, i) * T(r, j);
          M(i, j) += a;
        }
      if (k == 0) {
        MUU Mu = M.template topLeftCorner<NU, NU>();
        if (!cholesky_lower(&Mu)) return false;
        w.Luu = Mu;
        continue;
      }
      if (!cholesky_lower(&M)) return false;
      w.Luu = M.template topLeftCorner<NU, NU>();
      w.Lxu = M.template bottomLeftCorner<NX, NU>();
      w.Lp = M.template bottomRightCorner<NX, NX>();
    }
    return true;
  }

  // In-place Cholesky of a small fixed-size SPD matrix: the lower triangle becomes L (M = L L'),
  // the strict upper triangle is zeroed. False when not positive definite.
  template <int N>
  static bool cholesky_lower(Eigen::Matrix<double, N, N>* Mp) {
    Eigen::Matrix<double, N, N>& M = *Mp;
    for (int j = 0; j < N; ++j) {
      double d = M(j, j);
      for (int k = 0; k < j; ++k) d -= M(j, k) * M(j, k);
      if (!(d > 0.0)) return false;
      d = std::sqrt(d);
      M(j, j) = d;
      const double inv = 1.0 / d;
      for (int i = j + 1; i < N; ++i) {
        double a = M(i, j);
        for (int k = 0; k < j; ++k) a -= M(i, k) * M(j, k);
        M(i, j) = a * inv;
      }
      for (int i = 0; i < j; ++i) M(i, j) = 0.0;
    }
    return true;
  }
  // L^-1 b and L^-T b for a small lower-triangular L.
  static VU solve_lower(const MUU& L, const VU& b) {
    VU x;
    for (int i = 0; i < NU; ++i) {
      double a = b[i];
      for (int k = 0; k < i; ++k) a -= L(i, k) * x[k];
      x[i] = a / L(i, i);
    }
    return x;
  }
  static VU solve_upper_t(const MUU& L, const VU& b) {
    VU x;
    for (int i = NU - 1; i >= 0; --i) {
      double a = b[i];
      for (int k = i + 1; k < NU; ++k) a -= L(k, i) * x[k];
      x[i] = a / L(i, i);
    }
    return x;
  }

  // Newton direction for the complementarity target sigma_mu (corrector: with the predictor's
  // second-order term), with the stored factorisation. Returns the largest step in (0, a_max]
  // that keeps slacks and multipliers non-negative, or -1 when the direction is not finite.
  double solve_direction(double sigma_mu, bool corrector, double a_max) {
    // Backward: reduced gradient r_z + G' ((r_c + lambda r_g) / t), then the Riccati vectors.
    //   k_ff = -R_bar^-1 r_bar,  p_k = q + A'v + K' r_bar = q + A'v - Lxu Luu^-1 r_bar.
    for (int k = m_; k >= 0; --k) {
      const Point& p = pt_[k];
      Work& w = work_[k];
      w.rc_lo = p.lam_lo.cwiseProduct(p.t_lo) - VI::Constant(sigma_mu);
      w.rc_hi = p.lam_hi.cwiseProduct(p.t_hi) - VI::Constant(sigma_mu);
      if (corrector) {
        w.rc_lo += dir_[k].lam_lo.cwiseProduct(dir_[k].t_lo);
        w.rc_hi += dir_[k].lam_hi.cwiseProduct(dir_[k].t_hi);
      }
      w.rc_lo = w.rc_lo.cwiseProduct(w.m_lo);
      w.rc_hi = w.rc_hi.cwiseProduct(w.m_hi);
      const VI v = (w.rc_lo + p.lam_lo.cwiseProduct(w.rg_lo)).cwiseProduct(w.it_lo) -
                   (w.rc_hi + p.lam_hi.cwiseProduct(w.rg_hi)).cwiseProduct(w.it_hi);
      VZ g = w.rz;
      g.template head<NU>() += v.template segment<NU>(NX);
      g.template tail<NX>() += v.template head<NX>();
      g.noalias() += w.DE.transpose() * v.template tail<NG>();
      if (k == m_) {
        w.p = g.template tail<NX>();
        continue;
      }
      const Work& wn = work_[k + 1];
      VX vv = wn.p;
      vv.noalias() += wn.Lp * (wn.Lp.transpose() * w.rb);
      const VZ gb = g + w.BA.transpose() * vv;  // [r_bar; q + A'v]
      w.kff = solve_lower(w.Luu, gb.template head<NU>());  // Luu^-1 r_bar
      if (k > 0) w.p = gb.template tail<NX>() - w.Lxu * w.kff;
      w.kff = -solve_upper_t(w.Luu, w.kff);
    }
    // Forward: u = K x + k_ff = k_ff - Luu^-T (Lxu' x), the states, multipliers, slacks.
    double a = a_max;
    dir_[0].x.setZero();
    for (int k = 0; k <= m_; ++k) {
      Point& dp = dir_[k];
      const Point& p = pt_[k];
      const Work& w = work_[k];
      if (k < m_) {
        dp.u = w.kff;
        if (k > 0) dp.u -= solve_upper_t(w.Luu, VU(w.Lxu.transpose() * dp.x));
        const VZ dz = zvec(dp.u, dp.x);
        Point& dn = dir_[k + 1];
        dn.x.noalias() = w.BA * dz;
        dn.x += w.rb;
        const Work& wn = work_[k + 1];
        dn.pi.noalias() = wn.Lp * (wn.Lp.transpose() * dn.x);
        dn.pi += wn.p;
      } else {
        dp.u.setZero();
      }
      const VI dc = constraint_value_z(w, zvec(dp.u, dp.x));
      dp.t_lo = (dc + w.rg_lo).cwiseProduct(w.m_lo);
      dp.t_hi = (w.rg_hi - dc).cwiseProduct(w.m_hi);
      dp.lam_lo = -(w.rc_lo + p.lam_lo.cwiseProduct(dp.t_lo)).cwiseProduct(w.it_lo);
      dp.lam_hi = -(w.rc_hi + p.lam_hi.cwiseProduct(dp.t_hi)).cwiseProduct(w.it_hi);
      for (int i = 0; i < NI; ++i) {
        if (dp.t_lo[i] < 0) a = std::min(a, -p.t_lo[i] / dp.t_lo[i]);
        if (dp.t_hi[i] < 0) a = std::min(a, -p.t_hi[i] / dp.t_hi[i]);
        if (dp.lam_lo[i] < 0) a = std::min(a, -p.lam_lo[i] / dp.lam_lo[i]);
        if (dp.lam_hi[i] < 0) a = std::min(a, -p.lam_hi[i] / dp.lam_hi[i]);
      }
    }
    return std::isfinite(dir_[m_].x.sum() + dir_[m_].pi.sum()) ? a : -1.0;
  }

  double mu_affine(double a) const {
    if (m_active_ == 0) return 0.0;
    double comp = 0.0;
    for (int k = 0; k <= m_; ++k) {
      const Point& p = pt_[k];
      const Point& dp = dir_[k];
      const Work& w = work_[k];
      comp += (p.lam_lo + a * dp.lam_lo).dot((p.t_lo + a * dp.t_lo).cwiseProduct(w.m_lo)) +
              (p.lam_hi + a * dp.lam_hi).dot((p.t_hi + a * dp.t_hi).cwiseProduct(w.m_hi));
    }
    return comp / m_active_;
  }

  void take_step(double a) {
    for (int k = 0; k <= m_; ++k) {
      Point& p = pt_[k];
      const Point& dp = dir_[k];
      if (k > 0) {
        p.x += a * dp.x;
        p.pi += a * dp.pi;
      }
      if (k < m_) p.u += a * dp.u;
      p.t_lo += a * dp.t_lo;
      p.t_hi += a * dp.t_hi;
      p.lam_lo += a * dp.lam_lo;
      p.lam_hi += a * dp.lam_hi;
    }
  }

  int m_;
  VX x0_ = VX::Zero();
  std::vector<Stage> data_;
  struct Primal {
    VX x; VU u; VX pi;
  };
  std::vector<Point> pt_, dir_;
  std::vector<Primal> best_;
  std::vector<Work> work_;
  QpInfo best_info_;
  int m_active_ = 0;
  double res_stat_ = 0, res_dyn_ = 0, res_ineq_ = 0, mu_ = 0, max_lam_ = 0;
};

}  // namespace skid::rti
