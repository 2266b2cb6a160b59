// The Riccati interior-point QP against dense references on random feasible QPs (fixed seeds):
// without inequalities, a dense solve of the KKT system; with inequalities, the active set the
// interior point finds is re-solved densely as an equality QP and its multipliers must have the
// right sign and the inactive constraints must hold (a KKT certificate of the convex QP).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "unit/rti_reference_qp.hpp"
#include "solver/rti/rate_qp.hpp"

namespace {

using skid::rti::QpInfo;
using skid::rti::QpSettings;
using skid::rti::QpStatus;

constexpr int NX = 5, NU = 2, NG = 2;
using Qp = skid::rti::RiccatiQp<NX, NU, NG>;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Gen {
  std::mt19937 rng;
  explicit Gen(unsigned seed) : rng(seed) {}
  double uni(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); }
  template <class M>
  M mat(double s) {
    M m;
    for (int i = 0; i < m.size(); ++i) m.data()[i] = uni(-s, s);
    return m;
  }
};

// Random convex QP; with_ineq: bounds and general constraints around a random feasible trajectory.
void fill_random(Qp* qp, Gen* g, bool with_ineq, double ineq_share) {
  const int m = qp->horizon();
  qp->x0() = g->mat<Qp::VX>(1.0);
  Qp::VX xf = qp->x0();
  for (int k = 0; k <= m; ++k) {
    auto& s = qp->stage(k);
    Eigen::Matrix<double, 7, 7> L = g->mat<Eigen::Matrix<double, 7, 7>>(1.0);
    Eigen::Matrix<double, 7, 7> H = L * L.transpose() + 0.1 * Eigen::Matrix<double, 7, 7>::Identity();
    s.Q = H.topLeftCorner<5, 5>();
    s.S = H.bottomLeftCorner<2, 5>();
    s.R = H.bottomRightCorner<2, 2>();
    s.q = g->mat<Qp::VX>(5.0);
    s.r = g->mat<Qp::VU>(5.0);
    s.A = Qp::MXX::Identity() + g->mat<Qp::MXX>(0.3);
    s.B = g->mat<Qp::MXU>(1.0);
    s.b = g->mat<Qp::VX>(0.5);
    s.D = g->mat<Qp::MGX>(1.0);
    s.E = g->mat<Qp::MGU>(1.0);
    const Qp::VU uf = g->mat<Qp::VU>(1.0);
    if (with_ineq) {
      auto maybe = [&](double v) { return g->uni(0, 1) < ineq_share ? v : (v < 0 ? -kInf : kInf); };
      const Qp::VG cf = k < m ? Qp::VG(s.D * xf + s.E * uf) : Qp::VG(s.D * xf);  // no u_M
      for (int i = 0; i < NX; ++i) {
        s.x_lo[i] = maybe(xf[i] - g->uni(0.05, 1.0));
        s.x_hi[i] = maybe(xf[i] + g->uni(0.05, 1.0));
      }
      for (int i = 0; i < NU; ++i) {
        s.u_lo[i] = maybe(uf[i] - g->uni(0.05, 1.0));
        s.u_hi[i] = maybe(uf[i] + g->uni(0.05, 1.0));
      }
      for (int i = 0; i < NG; ++i) {
        s.g_lo[i] = maybe(cf[i] - g->uni(0.05, 1.0));
        s.g_hi[i] = maybe(cf[i] + g->uni(0.05, 1.0));
      }
    }
    xf = s.A * xf + s.B * uf + s.b;
  }
}

// Dense form over w = [u_0, x_1, u_1, ..., x_{M-1}, u_{M-1}, x_M] (x_0 fixed).
struct Dense {
  int n = 0;
  Eigen::MatrixXd H, Aeq, Gin;  // equalities Aeq w = beq; inequalities Gin w >= hin
  Eigen::VectorXd f, beq, hin;
  std::vector<double> lam_qp;  // the interior point's multiplier of each row of Gin
  static int ux(int k) { return k == 0 ? 0 : NU + (k - 1) * (NX + NU); }  // x_k index (k >= 1)
  static int uu(int k) { return k == 0 ? 0 : ux(k) + NX; }

  explicit Dense(Qp& qp) {
    const int m = qp.horizon();
    n = NU + m * NX + (m - 1) * NU;
    H = Eigen::MatrixXd::Zero(n, n);
    f = Eigen::VectorXd::Zero(n);
    Aeq = Eigen::MatrixXd::Zero(m * NX, n);
    beq = Eigen::VectorXd::Zero(m * NX);
    std::vector<Eigen::RowVectorXd> rows;
    std::vector<double> rhs;
    const Qp::VX x0 = qp.x0();
    for (int k = 0; k <= m; ++k) {
      const auto& s = qp.stage(k);
      // cost
      if (k > 0) {
        H.block<NX, NX>(ux(k), ux(k)) += s.Q;
        f.segment<NX>(ux(k)) += s.q;
      }
      if (k < m) {
        H.block<NU, NU>(uu(k), uu(k)) += s.R;
        f.segment<NU>(uu(k)) += s.r;
        if (k > 0) {
          H.block<NU, NX>(uu(k), ux(k)) += s.S;
          H.block<NX, NU>(ux(k), uu(k)) += s.S.transpose();
        } else {
          f.segment<NU>(uu(0)) += s.S * x0;
        }
        // dynamics: x_{k+1} - A x_k - B u_k = b (+ A x0 at k = 0)
        const int r = k * NX;
        Aeq.block<NX, NX>(r, ux(k + 1)) = Eigen::Matrix<double, NX, NX>::Identity();
        if (k > 0) Aeq.block<NX, NX>(r, ux(k)) = -s.A;
        Aeq.block<NX, NU>(r, uu(k)) = -s.B;
        beq.segment<NX>(r) = s.b + (k == 0 ? Qp::VX(s.A * x0) : Qp::VX::Zero());
      }
      const auto& pt = qp.point(k);
      auto add = [&](const Eigen::RowVectorXd& row, double lo, double hi, double offset, int j) {
        if (std::isfinite(lo)) {
          rows.push_back(row); rhs.push_back(lo - offset); lam_qp.push_back(pt.lam_lo[j]);
        }
        if (std::isfinite(hi)) {
          rows.push_back(-row); rhs.push_back(-(hi - offset)); lam_qp.push_back(pt.lam_hi[j]);
        }
      };
      for (int i = 0; i < NX && k > 0; ++i) {
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(n);
        row[ux(k) + i] = 1;
        add(row, s.x_lo[i], s.x_hi[i], 0.0, i);
      }
      for (int i = 0; i < NU && k < m; ++i) {
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(n);
        row[uu(k) + i] = 1;
        add(row, s.u_lo[i], s.u_hi[i], 0.0, NX + i);
      }
      for (int i = 0; i < NG; ++i) {
        Eigen::RowVectorXd row = Eigen::RowVectorXd::Zero(n);
        double offset = 0.0;
        if (k > 0) row.segment<NX>(ux(k)) = s.D.row(i);
        else offset = s.D.row(i).dot(x0);
        if (k < m) row.segment<NU>(uu(k)) = s.E.row(i);
        add(row, s.g_lo[i], s.g_hi[i], offset, NX + NU + i);
      }
    }
    Gin.resize(rows.size(), n);
    hin.resize(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) { Gin.row(i) = rows[i]; hin[i] = rhs[i]; }
  }

  Eigen::VectorXd from_qp(const Qp& qp) const {
    Eigen::VectorXd w(n);
    for (int k = 0; k <= qp.horizon(); ++k) {
      if (k > 0) w.segment<NX>(ux(k)) = qp.point(k).x;
      if (k < qp.horizon()) w.segment<NU>(uu(k)) = qp.point(k).u;
    }
    return w;
  }

  // Equality QP with the rows `active` of Gin held at their bound: primal w and multipliers
  // (lambda of the active inequalities, sign convention H w + f - Gin' lambda + Aeq' nu = 0).
  void solve_eq(const std::vector<int>& active, Eigen::VectorXd* w, Eigen::VectorXd* lam) const {
    const int ne = Aeq.rows(), na = active.size();
    Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + ne + na, n + ne + na);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + ne + na);
    K.topLeftCorner(n, n) = H;
    K.block(0, n, n, ne) = Aeq.transpose();
    K.block(n, 0, ne, n) = Aeq;
    rhs.head(n) = -f;
    rhs.segment(n, ne) = beq;
    for (int j = 0; j < na; ++j) {
      K.block(0, n + ne + j, n, 1) = -Gin.row(active[j]).transpose();
      K.block(n + ne + j, 0, 1, n) = -Gin.row(active[j]);
      rhs[n + ne + j] = -hin[active[j]];
    }
    const Eigen::VectorXd sol = K.fullPivLu().solve(rhs);
    *w = sol.head(n);
    *lam = sol.tail(na);
  }
};

QpSettings tight() {
  QpSettings s;
  s.tol = 1e-8;
  s.max_iter = 60;
  return s;
}

TEST(RtiQp, EqualityConstrainedMatchesDenseKkt) {
  Gen g(11);
  for (int trial = 0; trial < 20; ++trial) {
    Qp qp(3 + trial);
    fill_random(&qp, &g, false, 0.0);
    const QpInfo info = qp.solve(tight());
    ASSERT_EQ(info.status, QpStatus::kSolved) << "trial " << trial;
    Dense d(qp);
    Eigen::VectorXd w, lam;
    d.solve_eq({}, &w, &lam);
    const Eigen::VectorXd wq = d.from_qp(qp);
    EXPECT_LT((wq - w).cwiseAbs().maxCoeff(), 1e-7 * (1.0 + w.cwiseAbs().maxCoeff())) << trial;
    EXPECT_LT((d.Aeq * wq - d.beq).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(RtiQp, InequalityConstrainedSatisfiesKktAndMatchesActiveSetSolve) {
  Gen g(12345);
  int total_active = 0, clear_cases = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Qp qp(5 + trial % 26);
    fill_random(&qp, &g, true, trial % 2 ? 0.5 : 1.0);
    const QpInfo info = qp.solve(tight());
    ASSERT_EQ(info.status, QpStatus::kSolved) << "trial " << trial << " it " << info.iterations
                                              << " mu " << info.mu << " stat " << info.res_stat << " dyn " << info.res_dyn << " ineq " << info.res_ineq;
    double lam_max = 1.0;
    for (int k = 0; k <= qp.horizon(); ++k)
      lam_max = std::max({lam_max, qp.point(k).lam_lo.maxCoeff(), qp.point(k).lam_hi.maxCoeff()});
    EXPECT_LE(info.res_stat, 1e-8 * lam_max);
    EXPECT_LE(info.res_dyn, 1e-8);
    Dense d(qp);
    const Eigen::VectorXd wq = d.from_qp(qp);
    const Eigen::VectorXd slack = d.Gin * wq - d.hin;
    // Primal feasibility of the interior-point solution.
    EXPECT_GE(slack.minCoeff(), -1e-9) << trial;
    EXPECT_LT((d.Aeq * wq - d.beq).cwiseAbs().maxCoeff(), 1e-9) << trial;
    // Dense KKT certificate with the interior point's multipliers (nu_k = -pi_{k+1}):
    // stationarity, dual feasibility, complementarity. For a convex QP this bounds the
    // optimality gap: f(w) - f* <= sum lambda_i slack_i + |stationarity| * |w - w*|.
    const Eigen::VectorXd lam_in = Eigen::Map<const Eigen::VectorXd>(d.lam_qp.data(), d.lam_qp.size());
    Eigen::VectorXd nu(d.Aeq.rows());
    for (int k = 0; k < qp.horizon(); ++k) nu.segment<NX>(k * NX) = -qp.point(k + 1).pi;
    const Eigen::VectorXd stat = d.H * wq + d.f + d.Aeq.transpose() * nu - d.Gin.transpose() * lam_in;
    const double lam_scale = std::max(1.0, lam_in.size() ? lam_in.maxCoeff() : 0.0);
    EXPECT_LT(stat.cwiseAbs().maxCoeff(), 1e-7 * lam_scale) << trial;
    if (lam_in.size() > 0) {
      EXPECT_GE(lam_in.minCoeff(), 0.0) << trial;
    }
    double gap = 0.0;
    for (int i = 0; i < slack.size(); ++i) gap += lam_in[i] * std::max(slack[i], 0.0);
    EXPECT_LT(gap, 1e-8 * slack.size()) << trial;
    // Where the partition is clear (no weakly active constraint), the active set solved densely
    // as an equality QP gives the same point.
    std::vector<int> active;
    bool clear = true;
    for (int i = 0; i < slack.size(); ++i) {
      if (lam_in[i] > slack[i]) active.push_back(i);
      clear = clear && std::max(lam_in[i], slack[i]) > 1e-2 && std::min(lam_in[i], slack[i]) < 1e-5;
    }
    total_active += active.size();
    Eigen::MatrixXd Gact(active.size(), d.n);
    for (size_t j = 0; j < active.size(); ++j) Gact.row(j) = d.Gin.row(active[j]);
    Eigen::MatrixXd Jact(Gact.rows() + d.Aeq.rows(), d.n);
    Jact << Gact, d.Aeq;
    // Degenerate cases (weakly active or dependent active constraints) are left to the KKT check.
    if (!clear || Eigen::FullPivLU<Eigen::MatrixXd>(Jact).rank() < Jact.rows()) continue;
    ++clear_cases;
    Eigen::VectorXd w, lam;
    d.solve_eq(active, &w, &lam);
    const double scale = 1.0 + w.cwiseAbs().maxCoeff();
    // The interior point stays mu / lambda inside its active bounds: 1e-5 relative.
    EXPECT_LT((wq - w).cwiseAbs().maxCoeff(), 1e-5 * scale) << trial;
    if (lam.size() > 0) {
      EXPECT_GE(lam.minCoeff(), -1e-6) << trial;
    }
    EXPECT_GE((d.Gin * w - d.hin).minCoeff(), -1e-6) << trial;
    const double fd = 0.5 * w.dot(d.H * w) + d.f.dot(w);
    const double fq = 0.5 * wq.dot(d.H * wq) + d.f.dot(wq);
    EXPECT_NEAR(fq, fd, 1e-7 * (1.0 + std::abs(fd))) << trial;
  }
  EXPECT_GT(clear_cases, 50);
  EXPECT_GT(total_active, 40);  // the random problems do exercise the constraints
}

TEST(RtiQp, IterationLimitGivesFlaggedBestIterate) {
  Gen g(7);
  Qp qp(30);
  fill_random(&qp, &g, true, 1.0);
  QpSettings s = tight();
  s.max_iter = 2;
  const QpInfo info = qp.solve(s);
  EXPECT_EQ(info.status, QpStatus::kIterationLimit);
  EXPECT_TRUE(info.usable());
  EXPECT_EQ(info.iterations, 2);
  for (int k = 0; k <= 30; ++k) EXPECT_TRUE(qp.point(k).x.allFinite());
  // Strictly positive slacks and multipliers are kept.
  for (int k = 0; k <= 30; ++k) {
    EXPECT_GT(qp.point(k).t_lo.minCoeff(), 0.0);
    EXPECT_GE(qp.point(k).lam_lo.minCoeff(), 0.0);
  }
  // The same problem with a full budget converges from there.
  const QpInfo full = qp.solve(tight());
  EXPECT_TRUE(full.usable());
  EXPECT_LT(std::max(full.mu, full.res_ineq), 1e-7);
  EXPECT_GT(full.iterations, 2);
}

TEST(RtiQp, InfeasibleAndNonFiniteAreDetected) {
  {
    Gen g(3);
    Qp qp(10);
    fill_random(&qp, &g, false, 0.0);
    qp.stage(4).u_lo << 1.0, -kInf;
    qp.stage(4).u_hi << -1.0, kInf;  // empty box
    const QpInfo info = qp.solve(tight());
    EXPECT_EQ(info.status, QpStatus::kInfeasible);
    EXPECT_FALSE(info.usable());
  }
  {
    // Feasible boxes, but the general constraint at stage 3 contradicts them.
    Gen g(4);
    Qp qp(10);
    fill_random(&qp, &g, false, 0.0);
    auto& s = qp.stage(3);
    s.u_lo.setConstant(-1.0);
    s.u_hi.setConstant(1.0);
    s.D.setZero();
    s.E.setZero();
    s.E(0, 0) = 1.0;
    s.g_lo[0] = 5.0;  // u_0 >= 5 and u_0 <= 1
    const QpInfo info = qp.solve(tight());
    EXPECT_FALSE(info.status == QpStatus::kSolved) << skid::rti::to_string(info.status);
    EXPECT_GT(std::max(info.res_ineq, info.res_stat), 1e-3);
  }
  {
    Gen g(5);
    Qp qp(10);
    fill_random(&qp, &g, true, 1.0);
    qp.stage(6).q[2] = std::numeric_limits<double>::quiet_NaN();
    const QpInfo info = qp.solve(tight());
    EXPECT_EQ(info.status, QpStatus::kNonFinite);
    EXPECT_FALSE(info.usable());
  }
}

TEST(RtiQp, WarmStartFromSolutionConvergesQuickly) {
  Gen g(21);
  Qp qp(30);
  fill_random(&qp, &g, true, 1.0);
  const QpInfo cold = qp.solve(tight());
  ASSERT_EQ(cold.status, QpStatus::kSolved);
  const Eigen::VectorXd w0 = Dense(qp).from_qp(qp);
  QpSettings s = tight();
  s.warm_start_primal = true;
  s.warm_start_duals = true;
  s.slack_min = 1e-12;
  s.lam_min = 1e-12;
  const QpInfo warm = qp.solve(s);
  ASSERT_EQ(warm.status, QpStatus::kSolved);
  EXPECT_LT(warm.iterations, cold.iterations);
  EXPECT_LT((Dense(qp).from_qp(qp) - w0).cwiseAbs().maxCoeff(), 1e-7);
}

}  // namespace

// The structured solver of the SQP's QP (previous control in the state) against the generic
// 5-state solver above on the same random problems.
namespace {

using skid::rti::RateQp;

// Random feasible problems with the rate structure, solved by the structured solver and by the
// generic 5-state one. euler_a: A = [1 0 a; 0 1 b; 0 0 1] exactly, which takes the structured
// path's cheaper branch; that branch must then equal the general one (forced by an entry far
// below rounding) to 1e-12.
void expect_rate_qp_matches_generic(unsigned seed, bool euler_a, double tol) {
  Gen g(seed);
  const double dt = 0.1;
  int active = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int m = 3 + trial % 30;
    RateQp rq(m, dt);
    Qp gq(m);
    rq.x0() = g.mat<RateQp::V3>(1.0);
    rq.p0() = g.mat<RateQp::V2>(0.5);
    gq.x0() << rq.x0(), rq.p0();
    RateQp::V3 xf = rq.x0();
    RateQp::V2 uprev = rq.p0();
    for (int j = 0; j <= m; ++j) {
      auto& r = rq.stage(j);
      auto& s = gq.stage(j);
      if (j < m) {
        Eigen::Matrix<double, 5, 8> J = g.mat<Eigen::Matrix<double, 5, 8>>(1.0);
        const Eigen::Matrix<double, 5, 5> H = J * J.transpose() + 0.05 * Eigen::Matrix<double, 5, 5>::Identity();
        r.Qx = H.topLeftCorner<3, 3>();
        r.S = H.bottomLeftCorner<2, 3>();
        r.R = H.bottomRightCorner<2, 2>();
        r.qx = g.mat<RateQp::V3>(3.0);
        r.r = g.mat<RateQp::V2>(3.0);
        if (euler_a) {
          r.A.setIdentity();
          r.A(0, 2) = g.uni(-0.05, 0.05);
          r.A(1, 2) = g.uni(-0.05, 0.05);
        } else {
          r.A = RateQp::M3::Identity() + g.mat<RateQp::M3>(0.2);
        }
        r.B = g.mat<RateQp::M32>(0.5);
        r.b = g.mat<RateQp::V3>(0.2);
        // Feasible around a random trajectory.
        const RateQp::V2 uf = uprev + g.mat<RateQp::V2>(0.3);
        for (int i = 0; i < 2; ++i) {
          r.u_lo[i] = uf[i] - g.uni(0.05, 0.5);
          r.u_hi[i] = uf[i] + g.uni(0.05, 0.5);
          const double rate = (uf[i] - uprev[i]) / dt;
          r.rate_lo[i] = rate - g.uni(0.1, 2.0);
          r.rate_hi[i] = rate + g.uni(0.1, 2.0);
        }
        if (j > 0 && trial % 3 == 0)
          for (int i = 0; i < 3; ++i) {
            r.x_lo[i] = xf[i] - g.uni(0.05, 1.0);
            r.x_hi[i] = xf[i] + g.uni(0.05, 1.0);
          }
        // Generic form: state [x; p], input u.
        s.A.setZero();
        s.A.topLeftCorner<3, 3>() = r.A;
        s.B.setZero();
        s.B.topRows<3>() = r.B;
        s.B.bottomRows<2>().setIdentity();
        s.b.setZero();
        s.b.head<3>() = r.b;
        s.Q.setZero();
        s.Q.topLeftCorner<3, 3>() = r.Qx;
        s.S.setZero();
        s.S.leftCols<3>() = r.S;
        s.R = r.R;
        s.q.setZero();
        s.q.head<3>() = r.qx;
        s.r = r.r;
        s.u_lo = r.u_lo;
        s.u_hi = r.u_hi;
        s.D.setZero();
        s.D.rightCols<2>() = -Eigen::Matrix2d::Identity() / dt;
        s.E = Eigen::Matrix2d::Identity() / dt;
        s.g_lo = r.rate_lo;
        s.g_hi = r.rate_hi;
        s.x_lo.head<3>() = r.x_lo;
        s.x_hi.head<3>() = r.x_hi;
        xf = r.A * xf + r.B * uf + r.b;
        uprev = uf;
      } else {
        Eigen::Matrix<double, 5, 8> J = g.mat<Eigen::Matrix<double, 5, 8>>(1.0);
        rq.terminal_Q() = J * J.transpose();
        rq.terminal_q() = g.mat<RateQp::V5>(3.0);
        s.Q = rq.terminal_Q();
        s.q = rq.terminal_q();
        if (trial % 3 == 0)
          for (int i = 0; i < 3; ++i) {
            r.x_lo[i] = s.x_lo[i] = xf[i] - g.uni(0.05, 1.0);
            r.x_hi[i] = s.x_hi[i] = xf[i] + g.uni(0.05, 1.0);
          }
      }
    }
    QpSettings st = tight();
    st.tol = 1e-10;
    const QpInfo ir = rq.solve(st);
    if (euler_a) {
      RateQp rg = rq;
      for (int j = 0; j < m; ++j) rg.stage(j).A(0, 1) = 1e-300;
      const QpInfo ig2 = rg.solve(st);
      ASSERT_EQ(ir.status, ig2.status) << trial;
      EXPECT_EQ(ir.iterations, ig2.iterations) << trial;
      for (int j = 0; j <= m; ++j) {
        EXPECT_LT((rq.point(j).x - rg.point(j).x).cwiseAbs().maxCoeff(), 1e-12) << trial << " " << j;
        EXPECT_LT((rq.point(j).u - rg.point(j).u).cwiseAbs().maxCoeff(), 1e-12) << trial << " " << j;
        EXPECT_LT((rq.point(j).pix - rg.point(j).pix).cwiseAbs().maxCoeff(), 1e-10) << trial << " " << j;
      }
    }
    const QpInfo ig = gq.solve(st);
    ASSERT_TRUE(ir.usable()) << trial << " " << skid::rti::to_string(ir.status);
    ASSERT_TRUE(ig.usable()) << trial;
    EXPECT_LT(std::max(ir.mu, ir.res_ineq), 1e-8) << trial;
    double du = 0.0, dx = 0.0;
    for (int j = 0; j <= m; ++j) {
      dx = std::max(dx, (rq.point(j).x - gq.point(j).x.head<3>()).cwiseAbs().maxCoeff());
      if (j < m) {
        du = std::max(du, (rq.point(j).u - gq.point(j).u).cwiseAbs().maxCoeff());
        const auto& r = rq.stage(j);
        const RateQp::V2 u = rq.point(j).u;
        const RateQp::V2 rate = (u - (j == 0 ? rq.p0() : RateQp::V2(rq.point(j - 1).u))) / dt;
        EXPECT_GE((u - r.u_lo).minCoeff(), -1e-9);
        EXPECT_GE((r.u_hi - u).minCoeff(), -1e-9);
        EXPECT_GE((rate - r.rate_lo).minCoeff(), -1e-8);
        EXPECT_GE((r.rate_hi - rate).minCoeff(), -1e-8);
        active += (u - r.u_lo).minCoeff() < 1e-6 || (r.u_hi - u).minCoeff() < 1e-6 ||
                  (rate - r.rate_lo).minCoeff() < 1e-5 || (r.rate_hi - rate).minCoeff() < 1e-5;
      }
    }
    EXPECT_LT(du, tol) << trial;
    EXPECT_LT(dx, tol) << trial;
  }
  EXPECT_GT(active, 100);
}

TEST(RtiRateQp, MatchesGenericSolverOnTheSameProblem) {
  expect_rate_qp_matches_generic(777, false, 1e-6);
}

// Near-integrator (Euler) dynamics over long horizons: the two solvers agree less tightly than on
// contracting random A (the structured solver's general path gives the same).
TEST(RtiRateQp, EulerStructuredDynamicsMatchGenericSolver) {
  expect_rate_qp_matches_generic(4242, true, 2e-4);
}

}  // namespace
