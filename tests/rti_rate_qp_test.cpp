// The structured QP (rti_rate_qp.hpp) with explicit-Euler dynamics Jacobians, whose exact zero
// and unit entries take a cheaper path through the factorisation and the solves, against the
// generic dense-block solver (rti_qp.hpp) on the same problems.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "../src/rti_qp.hpp"
#include "../src/rti_rate_qp.hpp"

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
using skid::rti::RateQp;

QpSettings tight() {
  QpSettings s;
  s.tol = 1e-8;
  s.max_iter = 60;
  return s;
}

TEST(RtiRateQp, EulerStructuredDynamicsMatchGenericSolver) {
  Gen g(4242);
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
        // Explicit Euler on SE(2): A = [1 0 a; 0 1 b; 0 0 1] exactly (the structured path).
        r.A.setIdentity();
        r.A(0, 2) = g.uni(-0.05, 0.05);
        r.A(1, 2) = g.uni(-0.05, 0.05);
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
    // The same problem through the general path: an off-pattern entry far below rounding.
    RateQp rg = rq;
    for (int j = 0; j < m; ++j) rg.stage(j).A(0, 1) = 1e-300;
    const QpInfo ig2 = rg.solve(st);
    const QpInfo ir = rq.solve(st);
    ASSERT_EQ(ir.status, ig2.status) << trial;
    EXPECT_EQ(ir.iterations, ig2.iterations) << trial;
    for (int j = 0; j <= m; ++j) {
      EXPECT_LT((rq.point(j).x - rg.point(j).x).cwiseAbs().maxCoeff(), 1e-12) << trial << " " << j;
      EXPECT_LT((rq.point(j).u - rg.point(j).u).cwiseAbs().maxCoeff(), 1e-12) << trial << " " << j;
      EXPECT_LT((rq.point(j).pix - rg.point(j).pix).cwiseAbs().maxCoeff(), 1e-10) << trial << " " << j;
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
    // Near-integrator dynamics over long horizons: the two solvers agree less tightly than
    // on the contracting random A of rti_qp_test.cpp (the general path gives the same).
    EXPECT_LT(du, 2e-4) << trial;
    EXPECT_LT(dx, 2e-4) << trial;
  }
  EXPECT_GT(active, 100);
}

}  // namespace
