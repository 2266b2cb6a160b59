// Tests of skid::Model and the generated code under it: values against independent hand-written
// formulas, every Jacobian and Hessian against central finite differences at random points (fixed
// seed), integrator accuracy, dead-zone step properties, parameter validation.
#include "skid/model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

namespace skid {
namespace {

constexpr int kPoints = 200;  // random points per derivative test
// Five-point central differences: truncation ~ h^4 g^(5) / 30 with g^(k) ~ dzw^(1-k), plus
// round-off ~ 1e-16 |value| / h. The worst error measured over these points is 1e-9..1e-8
// relative to max(1, |value|); the tolerance keeps a 10x margin and still catches a 0.1 % error
// in any term. (Three-point differences reach 9e-7: the dead-zone step curves on the scale dzw.)
constexpr double kFdStep = 1e-5;
constexpr double kFdTol = 1e-7;

using Vec5 = Eigen::Matrix<double, 5, 1>;
using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;

// --- independent reference implementation (logistic with exp, not tanh as generated) ---------
double HandDeadZone(double w, const PlatformParams& p) {
  const double eps = p.dead_zone_width_rad_s / 10.0;
  const double z = (std::sqrt(w * w + eps * eps) - p.dead_zone_rad_s) / p.dead_zone_width_rad_s;
  return w / (1.0 + std::exp(-z));
}

Vec3 HandRate(const Pose& x, const WheelSpeeds& u, const PlatformParams& p) {
  const double gR = HandDeadZone(u[0], p), gL = HandDeadZone(u[1], p);
  const double v = p.wheel_radius_m / 2.0 * (gR + gL);
  const double w = p.wheel_radius_m / (2.0 * p.half_track_m) * (gR - gL);
  return Vec3(v * std::cos(x[2]), v * std::sin(x[2]), w);
}

Pose HandEuler(const Pose& x, const WheelSpeeds& u, const PlatformParams& p, double dt) {
  return x + dt * HandRate(x, u, p);
}

Pose HandRk4(const Pose& x, const WheelSpeeds& u, const PlatformParams& p, double dt) {
  const Vec3 k1 = HandRate(x, u, p);
  const Vec3 k2 = HandRate(x + dt / 2 * k1, u, p);
  const Vec3 k3 = HandRate(x + dt / 2 * k2, u, p);
  const Vec3 k4 = HandRate(x + dt * k3, u, p);
  return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
}

// --- random points ---------------------------------------------------------------------------
struct Point {
  PlatformParams params;
  Pose x;
  WheelSpeeds u;
  double dt_s;
};

class Sampler {
 public:
  explicit Sampler(unsigned seed) : rng_(seed) {}
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<>(lo, hi)(rng_); }
  Point Next() {
    Point pt;
    pt.params.wheel_radius_m = Uniform(0.3, 0.8);
    pt.params.half_track_m = Uniform(0.6, 1.3);
    pt.params.half_wheelbase_m = Uniform(0.8, 1.6);
    pt.params.dead_zone_rad_s = Uniform(0.0, 0.1);
    pt.params.dead_zone_width_rad_s = Uniform(0.005, 0.03);
    pt.x = Pose(Uniform(-20, 20), Uniform(-20, 20), Uniform(-7, 7));
    // Half the wheel speeds inside the step region, where the dead zone is most nonlinear.
    for (int i = 0; i < 2; ++i) {
      const double edge = pt.params.dead_zone_rad_s + 6 * pt.params.dead_zone_width_rad_s;
      pt.u[i] = (count_ % 2 == 0) ? Uniform(-4, 4) : Uniform(-edge, edge);
    }
    pt.dt_s = Uniform(0.01, 0.2);
    ++count_;
    return pt;
  }
  Vec3 Vec(double lo, double hi) { return Vec3(Uniform(lo, hi), Uniform(lo, hi), Uniform(lo, hi)); }

 private:
  std::mt19937 rng_;
  int count_ = 0;
};

Vec5 Stack(const Pose& x, const WheelSpeeds& u) {
  Vec5 z;
  z << x, u;
  return z;
}

// Five-point central-difference Jacobian of fun: R^5 -> R^m at z.
MatX FdJacobian(const std::function<VecX(const Vec5&)>& fun, const Vec5& z) {
  const VecX f0 = fun(z);
  MatX J(f0.size(), 5);
  for (int j = 0; j < 5; ++j) {
    const auto at = [&](double k) {
      Vec5 zk = z;
      zk[j] += k * kFdStep;
      return fun(zk);
    };
    J.col(j) = (at(-2) - 8 * at(-1) + 8 * at(1) - at(2)) / (12 * kFdStep);
  }
  return J;
}

::testing::AssertionResult Near(const MatX& got, const MatX& want, double tol) {
  const double scale = std::max(1.0, want.cwiseAbs().maxCoeff());
  const double err = (got - want).cwiseAbs().maxCoeff();
  if (got.allFinite() && err <= tol * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "max error " << err << " > " << tol * scale << "\ngot\n"
                                       << got << "\nwant\n" << want;
}

// --- values against the hand formulas --------------------------------------------------------
TEST(ModelTest, RateMatchesHandFormula) {
  Sampler s(1);
  for (int k = 0; k < kPoints; ++k) {
    const Point pt = s.Next();
    const Model m(pt.params);
    EXPECT_TRUE(Near(m.rate(pt.x, pt.u), HandRate(pt.x, pt.u, pt.params), 1e-12)) << k;
    Vec3 f;
    m.rate(pt.x, pt.u, &f, nullptr, nullptr);
    EXPECT_TRUE(Near(f, HandRate(pt.x, pt.u, pt.params), 1e-12)) << k;
    const WheelSpeeds g = m.effective(pt.u);
    EXPECT_NEAR(g[0], HandDeadZone(pt.u[0], pt.params), 1e-12);
    EXPECT_NEAR(g[1], HandDeadZone(pt.u[1], pt.params), 1e-12);
  }
}

TEST(ModelTest, RateIsRotatedTwistOfEffectiveSpeeds) {
  Sampler s(2);
  for (int k = 0; k < kPoints; ++k) {
    const Point pt = s.Next();
    const Model m(pt.params);
    const Vec2 t = m.twist(m.effective(pt.u));
    const Vec3 want(t[0] * std::cos(pt.x[2]), t[0] * std::sin(pt.x[2]), t[1]);
    EXPECT_TRUE(Near(m.rate(pt.x, pt.u), want, 1e-12)) << k;
  }
}

TEST(ModelTest, StepsMatchHandFormulas) {
  Sampler s(3);
  for (int k = 0; k < kPoints; ++k) {
    const Point pt = s.Next();
    const Model m(pt.params);
    EXPECT_TRUE(Near(m.step(Integrator::kEuler, pt.x, pt.u, pt.dt_s),
                     HandEuler(pt.x, pt.u, pt.params, pt.dt_s), 1e-12)) << k;
    EXPECT_TRUE(Near(m.step(Integrator::kRk4, pt.x, pt.u, pt.dt_s),
                     HandRk4(pt.x, pt.u, pt.params, pt.dt_s), 1e-12)) << k;
    for (Integrator integ : {Integrator::kEuler, Integrator::kRk4}) {
      Pose xn;
      m.step(integ, pt.x, pt.u, pt.dt_s, &xn, nullptr, nullptr);
      EXPECT_TRUE(Near(xn, m.step(integ, pt.x, pt.u, pt.dt_s), 1e-14)) << k;
    }
  }
}

TEST(ModelTest, Rk4IsCloseToFineEulerIntegration) {
  Sampler s(4);
  for (int k = 0; k < 20; ++k) {
    Point pt = s.Next();
    pt.u = WheelSpeeds(s.Uniform(-4, 4), s.Uniform(-4, 4));
    pt.dt_s = 0.1;
    const Model m(pt.params);
    const int n = 20000;
    Pose xf = pt.x;
    for (int i = 0; i < n; ++i) xf = m.step(Integrator::kEuler, xf, pt.u, pt.dt_s / n);
    const double rk4_err = (m.step(Integrator::kRk4, pt.x, pt.u, pt.dt_s) - xf).norm();
    const double euler_err = (m.step(Integrator::kEuler, pt.x, pt.u, pt.dt_s) - xf).norm();
    // Fine Euler's own error is ~ dt^2 |f'| / (2 n) ~ 1e-6 here; RK4's is ~ dt^5 ~ 1e-7.
    EXPECT_LT(rk4_err, 2e-5) << k;
    // and RK4 must beat a single Euler step clearly whenever the heading turns noticeably.
    if (euler_err > 1e-3) {
      EXPECT_LT(rk4_err, 0.05 * euler_err) << k;
    }
  }
}

// --- derivatives against finite differences --------------------------------------------------
TEST(ModelTest, RateJacobiansMatchFiniteDifferences) {
  Sampler s(5);
  for (int k = 0; k < kPoints; ++k) {
    const Point pt = s.Next();
    const Model m(pt.params);
    Vec3 f;
    Mat33 dfdx;
    Mat32 dfdu;
    m.rate(pt.x, pt.u, &f, &dfdx, &dfdu);
    const MatX fd = FdJacobian(
        [&](const Vec5& z) -> VecX { return m.rate(z.head<3>(), z.tail<2>()); },
        Stack(pt.x, pt.u));
    EXPECT_TRUE(Near(dfdx, fd.leftCols(3), kFdTol)) << k;
    EXPECT_TRUE(Near(dfdu, fd.rightCols(2), kFdTol)) << k;
    EXPECT_TRUE(Near(f, m.rate(pt.x, pt.u), 1e-14)) << k;
  }
}

TEST(ModelTest, StepJacobiansMatchFiniteDifferences) {
  for (Integrator integ : {Integrator::kEuler, Integrator::kRk4}) {
    Sampler s(6);
    for (int k = 0; k < kPoints; ++k) {
      const Point pt = s.Next();
      const Model m(pt.params);
      Pose xn;
      Mat33 A;
      Mat32 B;
      m.step(integ, pt.x, pt.u, pt.dt_s, &xn, &A, &B);
      const MatX fd = FdJacobian(
          [&](const Vec5& z) -> VecX { return m.step(integ, z.head<3>(), z.tail<2>(), pt.dt_s); },
          Stack(pt.x, pt.u));
      EXPECT_TRUE(Near(A, fd.leftCols(3), kFdTol)) << static_cast<int>(integ) << " " << k;
      EXPECT_TRUE(Near(B, fd.rightCols(2), kFdTol)) << static_cast<int>(integ) << " " << k;
    }
  }
}

TEST(ModelTest, StepHessiansMatchFiniteDifferencesOfJacobians) {
  for (Integrator integ : {Integrator::kEuler, Integrator::kRk4}) {
    Sampler s(7);
    for (int k = 0; k < kPoints; ++k) {
      const Point pt = s.Next();
      const Model m(pt.params);
      const Vec3 lambda = s.Vec(-5, 5);
      const Mat55 H = m.step_hessian(integ, pt.x, pt.u, pt.dt_s, lambda);
      // Gradient of lambda' F(z) is [A B]' lambda; its Jacobian is the contracted Hessian.
      const MatX fd = FdJacobian(
          [&](const Vec5& z) -> VecX {
            Mat33 A;
            Mat32 B;
            m.step(integ, z.head<3>(), z.tail<2>(), pt.dt_s, nullptr, &A, &B);
            Eigen::Matrix<double, 3, 5> AB;
            AB << A, B;
            return AB.transpose() * lambda;
          },
          Stack(pt.x, pt.u));
      EXPECT_TRUE(Near(H, fd, kFdTol)) << static_cast<int>(integ) << " " << k;
      EXPECT_TRUE(Near(H, H.transpose(), 1e-12)) << k;
    }
  }
}

ResidualWeights RandomWeights(Sampler* s) {
  ResidualWeights w;
  w.pose = s->Vec(0, 10);
  w.rate = s->Vec(0, 10);
  w.effort = Vec2(s->Uniform(0, 3), s->Uniform(0, 3));
  return w;
}

// Random weights and reference of a stage residual.
struct StageRef {
  ResidualWeights w;
  Pose xr;
  Vec3 xrd;
  WheelSpeeds ur;
};
StageRef RandomStageRef(Sampler* s) {
  StageRef r;
  r.w = RandomWeights(s);
  r.xr = s->Vec(-20, 20);
  r.xrd = s->Vec(-2, 2);
  r.ur = WheelSpeeds(s->Uniform(-4, 4), s->Uniform(-4, 4));
  return r;
}

TEST(ModelTest, ResidualMatchesHandFormula) {
  Sampler s(8);
  for (int k = 0; k < kPoints; ++k) {
    const Point pt = s.Next();
    const Model m(pt.params);
    const StageRef q = RandomStageRef(&s);
    Residual r;
    m.residual(pt.x, pt.u, q.xr, q.xrd, q.ur, q.w, &r, nullptr);
    Residual want;
    want << q.w.pose.cwiseProduct(pt.x - q.xr),
        q.w.rate.cwiseProduct(HandRate(pt.x, pt.u, pt.params) - q.xrd),
        q.w.effort.cwiseProduct(pt.u - q.ur);
    EXPECT_TRUE(Near(r, want, 1e-12)) << k;
  }
}

TEST(ModelTest, ResidualDerivativesMatchFiniteDifferences) {
  Sampler s(9);
  for (int k = 0; k < kPoints; ++k) {
    const Point pt = s.Next();
    const Model m(pt.params);
    const StageRef q = RandomStageRef(&s);
    Residual mult;
    for (int i = 0; i < 8; ++i) mult[i] = s.Uniform(-5, 5);

    ResidualJac J;
    m.residual(pt.x, pt.u, q.xr, q.xrd, q.ur, q.w, nullptr, &J);
    const MatX fd_J = FdJacobian(
        [&](const Vec5& z) -> VecX {
          Residual r;
          m.residual(z.head<3>(), z.tail<2>(), q.xr, q.xrd, q.ur, q.w, &r, nullptr);
          return r;
        },
        Stack(pt.x, pt.u));
    EXPECT_TRUE(Near(J, fd_J, kFdTol)) << k;

    const Mat55 H = m.residual_hessian(pt.x, pt.u, q.w, mult);
    const MatX fd_H = FdJacobian(
        [&](const Vec5& z) -> VecX {
          ResidualJac Jz;
          m.residual(z.head<3>(), z.tail<2>(), q.xr, q.xrd, q.ur, q.w, nullptr, &Jz);
          return Jz.transpose() * mult;
        },
        Stack(pt.x, pt.u));
    EXPECT_TRUE(Near(H, fd_H, kFdTol)) << k;
    EXPECT_TRUE(Near(H, H.transpose(), 1e-12)) << k;
  }
}

// The fused stage function (used by the SQP's linearisation) against the separate calls, whose
// values and derivatives the tests above check: equal to rounding for both integrators.
TEST(ModelTest, StageEqualsStepJacobiansAndResidual) {
  Sampler s(10);
  for (int k = 0; k < kPoints; ++k) {
    const Point pt = s.Next();
    const Model m(pt.params);
    const StageRef q = RandomStageRef(&s);
    for (Integrator integ : {Integrator::kEuler, Integrator::kRk4}) {
      Pose xn, xn_want;
      Mat33 A, A_want;
      Mat32 B, B_want;
      Residual r, r_want;
      ResidualJac J, J_want;
      m.stage(integ, pt.x, pt.u, pt.dt_s, q.xr, q.xrd, q.ur, q.w, &xn, &A, &B, &r, &J);
      m.step(integ, pt.x, pt.u, pt.dt_s, &xn_want, &A_want, &B_want);
      m.residual(pt.x, pt.u, q.xr, q.xrd, q.ur, q.w, &r_want, &J_want);
      EXPECT_TRUE(Near(xn, xn_want, 1e-12)) << k;
      EXPECT_TRUE(Near(A, A_want, 1e-12)) << k;
      EXPECT_TRUE(Near(B, B_want, 1e-12)) << k;
      EXPECT_TRUE(Near(r, r_want, 1e-12)) << k;
      EXPECT_TRUE(Near(J, J_want, 1e-12)) << k;
    }
  }
}

// --- dead-zone step --------------------------------------------------------------------------
// Scans w over [-5, 5] rad/s and reports the first violation of each property (not 1e5 messages).
TEST(ModelTest, DeadZoneStepProperties) {
  for (double dz : {0.0, 0.05, 0.2}) {
    for (double width : {0.002, 0.01, 0.03}) {
      PlatformParams p;
      p.dead_zone_rad_s = dz;
      p.dead_zone_width_rad_s = width;
      const Model m(p);
      const auto g = [&](double w) { return m.effective(WheelSpeeds(w, -w)); };
      SCOPED_TRACE(::testing::Message() << "dz " << dz << " width " << width);
      EXPECT_EQ(g(0.0)[0], 0.0);
      EXPECT_EQ(g(0.0)[1], 0.0);
      double prev = -INFINITY;
      double first_bad[6] = {NAN, NAN, NAN, NAN, NAN, NAN};
      const auto flag = [&](int i, bool bad, double w) {
        if (bad && std::isnan(first_bad[i])) first_bad[i] = w;
      };
      for (int k = -50000; k <= 50000; ++k) {
        const double w = 1e-4 * k;
        const WheelSpeeds gw = g(w);
        flag(0, gw[1] != -gw[0], w);  // odd: g(-w) = -g(w)
        // Monotone; strictly outside the dead zone. (Deep inside, g underflows to exactly 0:
        // 1 + tanh(h) rounds to 0 for h < -19, i.e. |w| < dz - 38 dzw.)
        flag(1, gw[0] < prev || (std::abs(w) > dz && !(gw[0] > prev)), w);
        prev = gw[0];
        // Below dz - 3 dzw at most 6 % of the command passes (logistic(-3 + 0.1) = 0.052),
        // below dz - 10 dzw at most 0.01 % (logistic(-9.9) = 5e-5) ...
        flag(2, std::abs(w) < dz - 3 * width && std::abs(gw[0]) > 0.06 * std::abs(w), w);
        flag(3, std::abs(w) < dz - 10 * width && std::abs(gw[0]) > 1e-4 * std::abs(w), w);
        // ... and above dz + 5 dzw at least 99.33 % of it (1 - logistic(5) = 0.0067).
        flag(4, std::abs(w) > dz + 5 * width && std::abs(gw[0] - w) > 0.0067 * std::abs(w), w);
        flag(5, std::abs(gw[0]) > std::abs(w), w);  // never amplifies
      }
      const char* names[6] = {"odd", "monotone", "below dz - 3 dzw", "below dz - 10 dzw",
                              "above dz + 5 dzw", "never amplifies"};
      for (int i = 0; i < 6; ++i) {
        EXPECT_TRUE(std::isnan(first_bad[i])) << names[i] << " fails first at w = " << first_bad[i];
      }
    }
  }
}

TEST(ModelTest, DeadZoneAbsorbsSmallCommandsInTheRate) {
  PlatformParams p;  // defaults: dz 0.05, width 0.01
  const Model m(p);
  const Vec3 f = m.rate(Pose::Zero(), WheelSpeeds(0.01, -0.01));
  EXPECT_LT(f.norm(), 1e-4);
  const Vec3 f_big = m.rate(Pose::Zero(), WheelSpeeds(1.0, 1.0));
  EXPECT_NEAR(f_big[0], p.wheel_radius_m, 1e-3 * p.wheel_radius_m);
}

TEST(ModelTest, StaysFiniteForSharpStepsAndZeroSpeed) {
  PlatformParams p;
  p.dead_zone_rad_s = 2.0;
  p.dead_zone_width_rad_s = 1e-5;  // dz / dzw = 2e5: exp() would overflow, tanh does not
  const Model m(p);
  for (double w : {0.0, 1e-9, 1.0, 2.0, 3.0, -3.0}) {
    const WheelSpeeds u(w, 0.5 * w);
    Vec3 f;
    Mat33 dfdx;
    Mat32 dfdu;
    m.rate(Pose(1, 2, 3), u, &f, &dfdx, &dfdu);
    EXPECT_TRUE(f.allFinite() && dfdx.allFinite() && dfdu.allFinite()) << w;
    EXPECT_TRUE(m.step_hessian(Integrator::kRk4, Pose(1, 2, 3), u, 0.1, Vec3(1, 1, 1)).allFinite())
        << w;
    ResidualWeights wt;
    wt.rate = Vec3(1, 1, 1);
    EXPECT_TRUE(m.residual_hessian(Pose(1, 2, 3), u, wt, Residual::Ones()).allFinite()) << w;
  }
}

// --- plain kinematics -----------------------------------------------------------------------
TEST(ModelTest, TwistAndWheelSpeedsAreInverse) {
  Sampler s(10);
  for (int k = 0; k < kPoints; ++k) {
    const Point pt = s.Next();
    const Model m(pt.params);
    EXPECT_TRUE(Near(m.wheel_speeds(m.twist(pt.u)[0], m.twist(pt.u)[1]), pt.u, 1e-12)) << k;
    const double v = s.Uniform(-2, 2), w = s.Uniform(-1, 1);
    EXPECT_TRUE(Near(m.twist(m.wheel_speeds(v, w)), Vec2(v, w), 1e-12)) << k;
  }
  PlatformParams p;
  p.wheel_radius_m = 0.5;
  p.half_track_m = 1.0;
  const Model m(p);
  // Equal wheels drive straight at r w; opposite wheels turn in place at r w / c.
  EXPECT_TRUE(Near(m.twist(WheelSpeeds(2, 2)), Vec2(1.0, 0.0), 1e-15));
  EXPECT_TRUE(Near(m.twist(WheelSpeeds(2, -2)), Vec2(0.0, 1.0), 1e-15));
  EXPECT_TRUE(Near(m.wheel_speeds(0.0, 0.5), WheelSpeeds(1.0, -1.0), 1e-15));
}

// --- parameter validation -------------------------------------------------------------------
TEST(ModelTest, DefaultParamsAreValid) {
  std::string err = "stale";
  EXPECT_TRUE(PlatformParams().IsValid(&err));
  EXPECT_EQ(err, "");
  EXPECT_TRUE(PlatformParams().IsValid(nullptr));
}

TEST(ModelTest, IsValidRejectsBadValuesNamingTheField) {
  struct Case {
    double PlatformParams::*field;
    double value;
    const char* message;
  };
  using P = PlatformParams;
  const std::vector<Case> cases = {
      {&P::wheel_radius_m, -1.0, "platform.wheel_radius_m: must be finite and > 0, got -1"},
      {&P::wheel_radius_m, 0.0, "platform.wheel_radius_m"},
      {&P::wheel_radius_m, NAN, "platform.wheel_radius_m: must be finite and > 0, got nan"},
      {&P::half_track_m, 0.0, "platform.half_track_m: must be finite and > 0, got 0"},
      {&P::half_track_m, INFINITY, "platform.half_track_m"},
      {&P::half_wheelbase_m, -0.5, "platform.half_wheelbase_m"},
      {&P::dead_zone_rad_s, -0.01, "platform.dead_zone_rad_s: must be finite and >= 0, got -0.01"},
      {&P::dead_zone_rad_s, NAN, "platform.dead_zone_rad_s"},
      {&P::dead_zone_width_rad_s, 0.0, "platform.dead_zone_width_rad_s"},
      {&P::dead_zone_width_rad_s, -1e-3, "platform.dead_zone_width_rad_s"},
  };
  for (const Case& c : cases) {
    PlatformParams p;
    p.*(c.field) = c.value;
    std::string err;
    EXPECT_FALSE(p.IsValid(&err)) << c.message;
    EXPECT_NE(err.find(c.message), std::string::npos) << "got: " << err;
    EXPECT_FALSE(p.IsValid(nullptr));
  }
  PlatformParams zero_dz;
  zero_dz.dead_zone_rad_s = 0.0;  // no dead zone is allowed
  EXPECT_TRUE(zero_dz.IsValid(nullptr));
  // Every bad field is reported, not only the first.
  PlatformParams two;
  two.wheel_radius_m = -1;
  two.dead_zone_width_rad_s = 0;
  std::string err;
  EXPECT_FALSE(two.IsValid(&err));
  EXPECT_NE(err.find("wheel_radius_m"), std::string::npos) << err;
  EXPECT_NE(err.find("dead_zone_width_rad_s"), std::string::npos) << err;
}

}  // namespace
}  // namespace skid
