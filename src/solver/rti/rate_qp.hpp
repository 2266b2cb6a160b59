// Private to the rti backend: the SQP's QP with its structure exploited. The state of stage j
// is s_j = [x_j (3); p_j (2)] with p_j = u_{j-1} (the previous control), so that the rate bound
// is a stage constraint; the Riccati recursion works on the blocks (A acts on x only, p_{j+1} =
// u_j exactly), about a third of the flops of the dense 5x5 / 5x2 recursion of the tests'
// reference (tests/unit/rti_reference_qp.hpp), which solves the same QP generically.
//
//   min  sum_{j<M} 1/2 [x;u]' [Qx S'; S R] [x;u] + qx'x + r'u  +  1/2 s_M' QM s_M + qM's_M
//   s.t. x_0, p_0 given;  x_{j+1} = A_j x_j + B_j u_j + b_j,  p_{j+1} = u_j;
//        u_lo <= u_j <= u_hi,  rate_lo <= (u_j - p_j) / dt <= rate_hi  (j < M),
//        x_lo <= x_j <= x_hi  (j >= 1, optional: infinite = absent).
// This file supplies the structure (set-up, residuals, factorisation, direction); the interior
// point itself (Mehrotra predictor-corrector, one factorisation per iteration and two solves) is
// ipm.hpp's. All memory sized at construction; solve() does not allocate.
#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "solver/rti/ipm.hpp"  // QpSettings, QpStatus, QpInfo, ipm_solve

namespace skid::rti {

class RateQp {
 public:
  using V2 = Eigen::Matrix<double, 2, 1>;
  using V3 = Eigen::Matrix<double, 3, 1>;
  using V5 = Eigen::Matrix<double, 5, 1>;
  using M2 = Eigen::Matrix<double, 2, 2>;
  using M3 = Eigen::Matrix<double, 3, 3>;
  using M32 = Eigen::Matrix<double, 3, 2>;
  using M23 = Eigen::Matrix<double, 2, 3>;
  using M5 = Eigen::Matrix<double, 5, 5>;
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr double kTiny = std::numeric_limits<double>::min();

  struct Stage {
    M3 A = M3::Identity(); M32 B = M32::Zero(); V3 b = V3::Zero();  // j < M
    M3 Qx = M3::Zero(); M23 S = M23::Zero(); M2 R = M2::Zero();     // j < M
    V3 qx = V3::Zero(); V2 r = V2::Zero();
    V2 u_lo = V2::Constant(-kInf), u_hi = V2::Constant(kInf);        // j < M
    V2 rate_lo = V2::Constant(-kInf), rate_hi = V2::Constant(kInf);  // j < M
    V3 x_lo = V3::Constant(-kInf), x_hi = V3::Constant(kInf);        // j >= 1
  };

  // Inequalities of a stage, 10 entries: [u_lo (2), u_hi (2), rate_lo (2), rate_hi (2)] and
  // x bounds [x_lo (3), x_hi (3)] -> 14.
  static constexpr int NC = 14;
  using VC = Eigen::Matrix<double, NC, 1>;

  struct Point {
    V3 x = V3::Zero(); V2 u = V2::Zero(); V2 p = V2::Zero();  // p_j = u_{j-1}
    V3 pix = V3::Zero(); V2 pip = V2::Zero();  // multipliers of the dynamics into stage j
    VC lam = VC::Zero(), t = VC::Ones();
  };

  RateQp(int horizon, double dt) : m_(horizon), dt_(dt), inv_dt_(1.0 / dt), data_(horizon + 1),
      pt_(horizon + 1), dir_(horizon + 1), best_(horizon + 1), work_(horizon + 1) {}

  int horizon() const { return m_; }
  double dt() const { return dt_; }
  Stage& stage(int j) { return data_[j]; }
  const Stage& stage(int j) const { return data_[j]; }
  M5& terminal_Q() { return QM_; }
  V5& terminal_q() { return qM_; }
  V3& x0() { return x0_; }
  V2& p0() { return p0_; }
  const Point& point(int j) const { return pt_[j]; }
  Point& point(int j) { return pt_[j]; }

  QpInfo solve(const QpSettings& s) {
    setup();
    // Without finite state bounds only the 8 wheel-speed and rate entries take part.
    if (any_x_bounds_) {
      Kernel<NC> k{this};
      return ipm_solve(k, s);
    }
    Kernel<8> k{this};
    return ipm_solve(k, s);
  }

 private:
  // The structure as ipm_solve sees it, with the first N inequalities of a stage taking part.
  template <int N>
  struct Kernel {
    RateQp* q;
    int stages() const { return q->m_ + 1; }
    int active() const { return q->m_active_; }
    void initialize(const QpSettings& s) { q->initialize<N>(s); }
    void residuals(IpmResiduals* r) { q->residuals<N>(r); }
    bool infeasible() const { return q->infeasible_box_; }
    bool factorize(const QpSettings& s) { return q->factorize<N>(s); }
    bool direction(double sigma_mu, bool corrector) {
      return q->solve_direction<N>(sigma_mu, corrector);
    }
    template <class F>
    void for_each_ineq(int j, F&& f) {
      Point& p = q->pt_[j];
      Point& d = q->dir_[j];
      Work& w = q->work_[j];
      f(p.lam.template head<N>(), p.t.template head<N>(), d.lam.template head<N>(),
        d.t.template head<N>(), w.m.template head<N>(), w.it.template head<N>(),
        w.il.template head<N>());
    }
    template <class F>
    void for_each_primal(int j, F&& f) {
      Point& p = q->pt_[j];
      Point& d = q->dir_[j];
      Primal& b = q->best_[j];
      f(p.x, d.x, b.x);
      f(p.u, d.u, b.u);
      f(p.p, d.p, b.p);
      f(p.pix, d.pix, b.pix);
      f(p.pip, d.pip, b.pip);
    }
  };

  struct Primal {  // the best iterate's copy of the primal and the dynamics multipliers
    V3 x; V2 u; V2 p; V3 pix; V2 pip;
  };
  struct Work {
    VC m, bnd;             // mask (1 = present), bound value (0 where absent)
    VC rg, rc, it, il;     // slack residual, complementarity rhs, 1 / t, 1 / lam (masked)
    V3 rx; V2 ru; V2 rp; V3 rb;  // stationarity (x, u, p), dynamics residual into j+1
    M2 L; M23 Yx; M2 Yp;   // Quu = L L', Y = L^-1 [Qux Qup]
    M3 Pxx; M32 Pxp; M2 Ppp;  // cost-to-go Hessian over [x; p]
    V3 px; V2 pp; V2 y;    // cost-to-go gradient, L^-1 q_u
    bool a_unit = false;   // A = [1 0 *; 0 1 *; 0 0 1] exactly (explicit Euler): cheaper products
  };

  // Constraint values c (so that the constraint is sign * c - bnd >= 0 in the layout below).
  // Layout: 0-1 u - u_lo, 2-3 u_hi - u, 4-5 (u-p)/dt - rate_lo, 6-7 rate_hi - (u-p)/dt,
  // 8-10 x - x_lo, 11-13 x_hi - x.
  template <int N>
  Eigen::Matrix<double, N, 1> slack_direction(const V3& dx, const V2& du, const V2& dp) const {
    Eigen::Matrix<double, N, 1> c;
    const V2 rate = (du - dp) * inv_dt_;
    c.template segment<2>(0) = du;
    c.template segment<2>(2) = -du;
    c.template segment<2>(4) = rate;
    c.template segment<2>(6) = -rate;
    if constexpr (N == NC) {
      c.template segment<3>(8) = dx;
      c.template segment<3>(11) = -dx;
    }
    return c;
  }
  template <int N>
  Eigen::Matrix<double, N, 1> slack_value(const Work& w, const V3& x, const V2& u, const V2& p) const {
    return slack_direction<N>(x, u, p) - w.bnd.template head<N>();
  }

  void setup() {
    m_active_ = 0;
    infeasible_box_ = false;
    any_x_bounds_ = false;
    for (int j = 0; j <= m_; ++j) {
      const Stage& d = data_[j];
      Work& w = work_[j];
      VC lo;  // as "sign * c >= lo"
      lo << d.u_lo, -d.u_hi, d.rate_lo, -d.rate_hi, d.x_lo, -d.x_hi;
      for (int i = 0; i < NC; ++i) {
        bool valid = i < 8 ? j < m_ : j > 0;
        valid = valid && std::abs(lo[i]) < 1e20;  // false for inf and NaN too
        w.m[i] = valid ? 1.0 : 0.0;
        w.bnd[i] = valid ? lo[i] : 0.0;
        m_active_ += valid;
        if (i >= 8 && valid) any_x_bounds_ = true;
      }
      if (j < m_ && ((d.u_lo - d.u_hi).maxCoeff() > 0 || (d.rate_lo - d.rate_hi).maxCoeff() > 0))
        infeasible_box_ = true;
      if (j > 0 && (d.x_lo - d.x_hi).maxCoeff() > 0) infeasible_box_ = true;
      const M3& A = d.A;
      w.a_unit = A(0, 0) == 1.0 && A(1, 0) == 0.0 && A(2, 0) == 0.0 && A(0, 1) == 0.0 &&
                 A(1, 1) == 1.0 && A(2, 1) == 0.0 && A(2, 2) == 1.0 &&
                 std::isfinite(A(0, 2) + A(1, 2));
    }
  }

  template <int N>
  void initialize(const QpSettings& s) {
    pt_[0].x = x0_;
    pt_[0].p = p0_;
    if (!s.warm_start_primal) {
      for (int j = 0; j <= m_; ++j) {
        Point& q = pt_[j];
        q.u.setZero();
        if (!s.warm_start_duals) {
          q.pix.setZero();
          q.pip.setZero();
        }
        if (j < m_) {
          pt_[j + 1].x = data_[j].A * q.x + data_[j].B * q.u + data_[j].b;
          pt_[j + 1].p = q.u;
        }
      }
    } else {
      for (int j = 1; j <= m_; ++j) pt_[j].p = pt_[j - 1].u;
      if (!s.warm_start_duals)
        for (int j = 0; j <= m_; ++j) {
          pt_[j].pix.setZero();
          pt_[j].pip.setZero();
        }
    }
    for (int j = 0; j <= m_; ++j) {
      Point& q = pt_[j];
      const Work& w = work_[j];
      const Eigen::Matrix<double, N, 1> c = slack_value<N>(w, q.x, q.u, q.p);
      for (int i = 0; i < N; ++i) {
        q.t[i] = w.m[i] > 0 ? std::max(c[i], s.slack_min) : 1.0;
        q.lam[i] = w.m[i] * (s.warm_start_duals ? std::max(q.lam[i], s.lam_min) : s.mu0 / q.t[i]);
      }
      if constexpr (N < NC) {  // absent state bounds: what the masked formula gives
        q.t.template tail<NC - N>().setOnes();
        q.lam.template tail<NC - N>().setZero();
      }
    }
  }

  // G' v for the inequality layout: contributions to (u, p, x).
  template <int N>
  void gt_times(const Eigen::Matrix<double, N, 1>& v, V2* gu, V2* gp, V3* gx) const {
    const V2 vr = (v.template segment<2>(4) - v.template segment<2>(6)) * inv_dt_;
    *gu = v.template segment<2>(0) - v.template segment<2>(2) + vr;
    *gp = -vr;
    if constexpr (N == NC) *gx = v.template segment<3>(8) - v.template segment<3>(11);
    else gx->setZero();
  }

  template <int N>
  void residuals(IpmResiduals* res) {
    using VN = Eigen::Matrix<double, N, 1>;
    double res_stat = 0.0, res_dyn = 0.0, res_ineq = 0.0;
    for (int j = 0; j <= m_; ++j) {
      const Stage& d = data_[j];
      const Point& q = pt_[j];
      Work& w = work_[j];
      const VN m = w.m.template head<N>(), t = q.t.template head<N>(), lam = q.lam.template head<N>();
      w.rg.template head<N>() = m.cwiseProduct(slack_value<N>(w, q.x, q.u, q.p) - t);
      w.it.template head<N>() = m.cwiseQuotient(t);
      w.il.template head<N>() = m.cwiseQuotient(lam.cwiseMax(kTiny));  // lam > 0 where present
      V2 gu, gp;
      V3 gx;
      gt_times<N>(lam, &gu, &gp, &gx);
      if (j < m_) {
        const Point& qn = pt_[j + 1];
        w.ru = d.R * q.u + d.S * q.x + d.r + d.B.transpose() * qn.pix + qn.pip - gu;
        if constexpr (N == NC)
          w.rx = d.Qx * q.x + d.S.transpose() * q.u + d.qx + d.A.transpose() * qn.pix - gx;
        else  // gx = 0 without state bounds
          w.rx = d.Qx * q.x + d.S.transpose() * q.u + d.qx + d.A.transpose() * qn.pix;
        w.rp = -gp;
        if (w.a_unit) {  // as in solve_direction: A x without its zero / unit products
          const M32& B = d.B;
          const V3& x = q.x;
          const V2& u = q.u;
          w.rb[0] = (((x[0] + d.A(0, 2) * x[2]) + (B(0, 0) * u[0] + B(0, 1) * u[1])) + d.b[0]) - qn.x[0];
          w.rb[1] = (((x[1] + d.A(1, 2) * x[2]) + (B(1, 0) * u[0] + B(1, 1) * u[1])) + d.b[1]) - qn.x[1];
          w.rb[2] = ((x[2] + (B(2, 0) * u[0] + B(2, 1) * u[1])) + d.b[2]) - qn.x[2];
        } else {
          w.rb = d.A * q.x + d.B * q.u + d.b - qn.x;
        }
        res_stat = std::max(res_stat, w.ru.cwiseAbs().maxCoeff());
        res_dyn = std::max(res_dyn, w.rb.cwiseAbs().maxCoeff());
      } else {
        V5 s5;
        s5 << q.x, q.p;
        const V5 r5 = QM_ * s5 + qM_;
        w.rx = r5.head<3>() - gx;
        w.rp = r5.tail<2>();
        w.ru.setZero();
        w.rb.setZero();
      }
      if (j > 0) {
        w.rx -= q.pix;
        w.rp -= q.pip;
        res_stat = std::max({res_stat, w.rx.cwiseAbs().maxCoeff(), w.rp.cwiseAbs().maxCoeff()});
      } else {
        w.rx.setZero();
        w.rp.setZero();
      }
      res_ineq = std::max(res_ineq, w.rg.template head<N>().cwiseAbs().maxCoeff());
    }
    *res = {res_stat, res_dyn, res_ineq};
  }

  static bool chol2(const M2& A, M2* L) {
    const double l00 = A(0, 0);
    if (!(l00 > 0.0)) return false;
    const double a = std::sqrt(l00);
    const double b = A(1, 0) / a;
    const double d = A(1, 1) - b * b;
    if (!(d > 0.0)) return false;
    *L << a, 0.0, b, std::sqrt(d);
    return true;
  }
  // L^-1 X for lower-triangular 2x2 L, column by column.
  template <int C>
  static Eigen::Matrix<double, 2, C> lsolve(const M2& L, const Eigen::Matrix<double, 2, C>& X) {
    Eigen::Matrix<double, 2, C> Y;
    const double i0 = 1.0 / L(0, 0), i1 = 1.0 / L(1, 1);
    Y.row(0) = X.row(0) * i0;
    Y.row(1) = (X.row(1) - L(1, 0) * Y.row(0)) * i1;
    return Y;
  }
  static V2 ltsolve(const M2& L, const V2& y) {  // L^-T y
    V2 x;
    x[1] = y[1] / L(1, 1);
    x[0] = (y[0] - L(1, 0) * x[1]) / L(0, 0);
    return x;
  }

  template <int N>
  bool factorize(const QpSettings& s) {
    {  // terminal: P_M = QM + barrier on x
      Work& w = work_[m_];
      const Point& q = pt_[m_];
      w.Pxx = QM_.topLeftCorner<3, 3>();
      if constexpr (N == NC) {
        const VC W = q.lam.cwiseProduct(w.it);
        w.Pxx.diagonal() += W.segment<3>(8) + W.segment<3>(11);
      }
      w.Pxp = QM_.topRightCorner<3, 2>();
      w.Ppp = QM_.bottomRightCorner<2, 2>();
      w.Pxx.diagonal().array() += s.reg;
      w.Ppp.diagonal().array() += s.reg;
    }
    for (int j = m_ - 1; j >= 0; --j) {
      const Stage& d = data_[j];
      const Point& q = pt_[j];
      Work& w = work_[j];
      const Work& wn = work_[j + 1];
      const Eigen::Matrix<double, N, 1> W = q.lam.template head<N>().cwiseProduct(w.it.template head<N>());
      const double idt2 = inv_dt_ * inv_dt_;
      const double wr0 = (W[4] + W[6]) * idt2, wr1 = (W[5] + W[7]) * idt2;
      // Scalar loops over the small blocks (about 150 multiply-adds; Eigen's expression
      // templates on 2x3 / 3x2 shapes cost about 1.6x the instructions here).
      const M3& P = wn.Pxx;
      const M32& B = d.B;
      const M3& A = d.A;
      double G[3][2];  // Pxx B + Pxp
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 2; ++c)
          G[r][c] = P(r, 0) * B(0, c) + P(r, 1) * B(1, c) + P(r, 2) * B(2, c) + wn.Pxp(r, c);
      // Quu = R + Ppp + B'Pxx B + B'Pxp + Pxp'B = R + Ppp + B'G + Pxp'B (lower triangle).
      double q00 = d.R(0, 0) + wn.Ppp(0, 0), q10 = 0.5 * (d.R(1, 0) + d.R(0, 1)) + wn.Ppp(1, 0),
             q11 = d.R(1, 1) + wn.Ppp(1, 1);
      for (int r = 0; r < 3; ++r) {
        q00 += B(r, 0) * G[r][0] + wn.Pxp(r, 0) * B(r, 0);
        q10 += 0.5 * (B(r, 1) * G[r][0] + wn.Pxp(r, 1) * B(r, 0) + B(r, 0) * G[r][1] +
                      wn.Pxp(r, 0) * B(r, 1));
        q11 += B(r, 1) * G[r][1] + wn.Pxp(r, 1) * B(r, 1);
      }
      q00 += W[0] + W[2] + wr0 + s.reg;
      q11 += W[1] + W[3] + wr1 + s.reg;
      M2 Quu;
      Quu << q00, q10, q10, q11;
      if (!chol2(Quu, &w.L)) {
        Quu.diagonal().array() += 1e-9 * (1.0 + Quu.diagonal().cwiseAbs().maxCoeff());
        if (!chol2(Quu, &w.L)) return false;
      }
      const double i00 = 1.0 / w.L(0, 0), i11 = 1.0 / w.L(1, 1), l10 = w.L(1, 0);
      // Yx = L^-1 (S + G'A), Yp = L^-1 diag(-wr).
      for (int c = 0; c < 3; ++c) {
        double a0, a1;
        if (w.a_unit && c < 2) {  // column c of A is the unit vector e_c
          a0 = d.S(0, c) + G[c][0];
          a1 = d.S(1, c) + G[c][1];
        } else if (w.a_unit) {
          a0 = d.S(0, c) + G[0][0] * A(0, c) + G[1][0] * A(1, c) + G[2][0];
          a1 = d.S(1, c) + G[0][1] * A(0, c) + G[1][1] * A(1, c) + G[2][1];
        } else {
          a0 = d.S(0, c) + G[0][0] * A(0, c) + G[1][0] * A(1, c) + G[2][0] * A(2, c);
          a1 = d.S(1, c) + G[0][1] * A(0, c) + G[1][1] * A(1, c) + G[2][1] * A(2, c);
        }
        const double y0 = a0 * i00;
        w.Yx(0, c) = y0;
        w.Yx(1, c) = (a1 - l10 * y0) * i11;
      }
      w.Yp(0, 0) = -wr0 * i00;
      w.Yp(0, 1) = 0.0;
      w.Yp(1, 0) = l10 * wr0 * i00 * i11;
      w.Yp(1, 1) = -wr1 * i11;
      if (j == 0) break;  // x_0, p_0 fixed: P_0 is not needed
      // Pxx = Qx + A'Pxx A - Yx'Yx (+ barrier on x), symmetric.
      double T[3][3];  // Pxx A
      if (w.a_unit) {
        // A = [1 0 a; 0 1 b; 0 0 1]: the same sums with the exact zero / unit terms dropped.
        const double a = A(0, 2), b = A(1, 2);
        for (int r = 0; r < 3; ++r) {
          T[r][0] = P(r, 0);
          T[r][1] = P(r, 1);
          T[r][2] = P(r, 0) * a + P(r, 1) * b + P(r, 2);
        }
        for (int c = 0; c < 3; ++c)
          for (int r = c; r < 3; ++r) {
            const double q = 0.5 * (d.Qx(r, c) + d.Qx(c, r));
            const double at = r == 0 ? q + T[0][c]
                            : r == 1 ? q + T[1][c]
                                     : q + a * T[0][c] + b * T[1][c] + T[2][c];
            const double v = at - w.Yx(0, r) * w.Yx(0, c) - w.Yx(1, r) * w.Yx(1, c);
            w.Pxx(r, c) = v;
            w.Pxx(c, r) = v;
          }
      } else {
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c)
            T[r][c] = P(r, 0) * A(0, c) + P(r, 1) * A(1, c) + P(r, 2) * A(2, c);
        for (int c = 0; c < 3; ++c)
          for (int r = c; r < 3; ++r) {
            const double v = 0.5 * (d.Qx(r, c) + d.Qx(c, r)) + A(0, r) * T[0][c] +
                             A(1, r) * T[1][c] + A(2, r) * T[2][c] - w.Yx(0, r) * w.Yx(0, c) -
                             w.Yx(1, r) * w.Yx(1, c);
            w.Pxx(r, c) = v;
            w.Pxx(c, r) = v;
          }
      }
      w.Pxx.diagonal().array() += s.reg;
      if constexpr (N == NC) w.Pxx.diagonal() += W.template segment<3>(8) + W.template segment<3>(11);
      // Pxp = -Yx' Yp, Ppp = diag(wr) - Yp' Yp; Yp(0, 1) = 0 drops those products.
      for (int r = 0; r < 3; ++r) {
        w.Pxp(r, 0) = -(w.Yx(0, r) * w.Yp(0, 0) + w.Yx(1, r) * w.Yp(1, 0));
        w.Pxp(r, 1) = -(w.Yx(1, r) * w.Yp(1, 1));
      }
      const double p01 = -(w.Yp(1, 0) * w.Yp(1, 1));
      w.Ppp << wr0 + s.reg - (w.Yp(0, 0) * w.Yp(0, 0) + w.Yp(1, 0) * w.Yp(1, 0)), p01, p01,
          wr1 + s.reg - w.Yp(1, 1) * w.Yp(1, 1);
    }
    return true;
  }

  // Newton direction for the complementarity target sigma_mu (corrector: with the predictor's
  // second-order term), with the stored factorisation. False when it is not finite.
  template <int N>
  bool solve_direction(double sigma_mu, bool corrector) {
    using VN = Eigen::Matrix<double, N, 1>;
    for (int j = m_; j >= 0; --j) {
      const Point& q = pt_[j];
      Work& w = work_[j];
      const VN lam = q.lam.template head<N>();
      VN rc = lam.cwiseProduct(q.t.template head<N>()) - VN::Constant(sigma_mu);
      if (corrector) rc += dir_[j].lam.template head<N>().cwiseProduct(dir_[j].t.template head<N>());
      rc = rc.cwiseProduct(w.m.template head<N>());
      w.rc.template head<N>() = rc;
      const VN v = (rc + lam.cwiseProduct(w.rg.template head<N>())).cwiseProduct(w.it.template head<N>());
      V2 gu, gp;
      V3 gx;
      gt_times<N>(v, &gu, &gp, &gx);
      gu += w.ru;
      gp += w.rp;
      gx += w.rx;
      if (j == m_) {
        w.px = gx;
        w.pp = gp;
        continue;
      }
      const Stage& d = data_[j];
      const Work& wn = work_[j + 1];
      const V3 vx = wn.px + wn.Pxx * w.rb;
      const V2 vp = wn.pp + wn.Pxp.transpose() * w.rb;
      const V2 qu = gu + d.B.transpose() * vx + vp;
      w.y = lsolve<1>(w.L, qu);
      if (j > 0) {
        if (w.a_unit) {  // A' vx with the exact zero / unit terms dropped (same rounding)
          const double a = d.A(0, 2), b = d.A(1, 2);
          w.px[0] = (gx[0] + vx[0]) - (w.Yx(0, 0) * w.y[0] + w.Yx(1, 0) * w.y[1]);
          w.px[1] = (gx[1] + vx[1]) - (w.Yx(0, 1) * w.y[0] + w.Yx(1, 1) * w.y[1]);
          w.px[2] = (gx[2] + ((a * vx[0] + b * vx[1]) + vx[2])) -
                    (w.Yx(0, 2) * w.y[0] + w.Yx(1, 2) * w.y[1]);
        } else {
          w.px = gx + d.A.transpose() * vx - w.Yx.transpose() * w.y;
        }
        w.pp = gp - w.Yp.transpose() * w.y;
      }
    }
    dir_[0].x.setZero();
    dir_[0].p.setZero();
    for (int j = 0; j <= m_; ++j) {
      Point& dq = dir_[j];
      const Point& q = pt_[j];
      const Work& w = work_[j];
      if (j < m_) {
        // u = -L^-T (y + Yx dx + Yp dp)
        dq.u = -ltsolve(w.L, V2(w.y + w.Yx * dq.x + w.Yp * dq.p));
        Point& dn = dir_[j + 1];
        const Stage& d = data_[j];
        if (w.a_unit) {
          const M32& B = d.B;
          const V3& x = dq.x;
          const V2& u = dq.u;
          dn.x[0] = ((x[0] + d.A(0, 2) * x[2]) + (B(0, 0) * u[0] + B(0, 1) * u[1])) + w.rb[0];
          dn.x[1] = ((x[1] + d.A(1, 2) * x[2]) + (B(1, 0) * u[0] + B(1, 1) * u[1])) + w.rb[1];
          dn.x[2] = (x[2] + (B(2, 0) * u[0] + B(2, 1) * u[1])) + w.rb[2];
        } else {
          dn.x = d.A * dq.x + d.B * dq.u + w.rb;
        }
        dn.p = dq.u;
        // The predictor needs only the primal and slack parts (the multipliers of the
        // dynamics are taken from the corrector; the last stage feeds the finiteness check).
        if (corrector || j + 1 == m_) {
          const Work& wn = work_[j + 1];
          dn.pix = wn.Pxx * dn.x + wn.Pxp * dn.p + wn.px;
          dn.pip = wn.Pxp.transpose() * dn.x + wn.Ppp * dn.p + wn.pp;
        }
      } else {
        dq.u.setZero();
      }
      const VN dt = (slack_direction<N>(dq.x, dq.u, dq.p) + w.rg.template head<N>())
                        .cwiseProduct(w.m.template head<N>());
      const VN dl = -(w.rc.template head<N>() + q.lam.template head<N>().cwiseProduct(dt))
                         .cwiseProduct(w.it.template head<N>());
      dq.t.template head<N>() = dt;
      dq.lam.template head<N>() = dl;
    }
    return std::isfinite(dir_[m_].x.sum() + dir_[m_].pix.sum() + dir_[m_].pip.sum());
  }

  int m_;
  double dt_, inv_dt_;
  V3 x0_ = V3::Zero();
  V2 p0_ = V2::Zero();
  M5 QM_ = M5::Zero();
  V5 qM_ = V5::Zero();
  std::vector<Stage> data_;
  std::vector<Point> pt_, dir_;
  std::vector<Primal> best_;
  std::vector<Work> work_;
  int m_active_ = 0;
  bool infeasible_box_ = false;
  bool any_x_bounds_ = false;
};

}  // namespace skid::rti
