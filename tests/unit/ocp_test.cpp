// MultipleShootingNlp: derivatives against central finite differences at random points (fixed
// seed), sparsity structure, bounds, Plan helpers and parameter validation.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <set>
#include <utility>

#include "skid/ocp.hpp"

namespace skid {
namespace {

constexpr int kSeed = 20261213;

struct Problem {
  Model model{PlatformParams{}};
  OcpParams params;
  std::unique_ptr<MultipleShootingNlp> nlp;
  OcpInput in;
};

// A small horizon keeps the dense finite-difference checks fast; the layout does not depend on N.
std::unique_ptr<Problem> make_problem(int horizon, Integrator integ, EffortTerm effort,
                                      std::mt19937* rng) {
  auto p = std::make_unique<Problem>();
  p->params.horizon = horizon;
  p->params.integrator = integ;
  p->params.effort = effort;
  p->nlp = std::make_unique<MultipleShootingNlp>(p->model, p->params);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  p->in.ref.resize(horizon);
  p->in.x0 = Pose(U(*rng), U(*rng), U(*rng));
  p->in.u0 = WheelSpeeds(0.3 + 0.2 * U(*rng), 0.3 + 0.2 * U(*rng));
  for (int k = 0; k <= horizon; ++k) {
    p->in.ref.pose[k] = Pose(2 * U(*rng), 2 * U(*rng), U(*rng));
    p->in.ref.rate[k] = Vec3(0.3 * U(*rng), 0.3 * U(*rng), 0.1 * U(*rng));
    p->in.ref.u_ff[k] = WheelSpeeds(0.45 + 0.3 * U(*rng), 0.45 + 0.3 * U(*rng));
  }
  p->nlp->set_input(p->in);
  return p;
}

// Random z with wheel speeds in [0.1, 0.8] rad/s (also across the dead-zone knee sometimes).
Eigen::VectorXd random_z(const MultipleShootingNlp& nlp, std::mt19937* rng) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::VectorXd z(nlp.num_variables());
  for (int i = 0; i < z.size(); ++i) z[i] = 2.0 * U(*rng);
  for (int k = 0; k < nlp.horizon(); ++k)
    for (int i = 0; i < 2; ++i) z[MultipleShootingNlp::u_index(k) + i] = 0.45 + 0.4 * U(*rng);
  z[MultipleShootingNlp::u_index(0)] = 0.05;  // at the dead-zone threshold (curved part)
  return z;
}

Eigen::MatrixXd dense_jacobian(const MultipleShootingNlp& nlp, const Eigen::VectorXd& z) {
  const int nnz = nlp.jacobian_nnz();
  std::vector<int> r(nnz), c(nnz);
  std::vector<double> v(nnz);
  nlp.jacobian_structure(r.data(), c.data());
  nlp.jacobian_values(z.data(), v.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(nlp.num_constraints(), nlp.num_variables());
  for (int i = 0; i < nnz; ++i) J(r[i], c[i]) += v[i];
  return J;
}

Eigen::MatrixXd dense_hessian(const MultipleShootingNlp& nlp,
                              MultipleShootingNlp::HessianKind kind, const Eigen::VectorXd& z,
                              double sigma, const Eigen::VectorXd& lambda) {
  const int nnz = nlp.hessian_nnz();
  std::vector<int> r(nnz), c(nnz);
  std::vector<double> v(nnz);
  nlp.hessian_structure(r.data(), c.data());
  nlp.hessian_values(kind, z.data(), sigma, lambda.data(), v.data());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nlp.num_variables(), nlp.num_variables());
  for (int i = 0; i < nnz; ++i) {
    H(r[i], c[i]) += v[i];
    if (r[i] != c[i]) H(c[i], r[i]) += v[i];
  }
  return H;
}

Eigen::VectorXd gradient(const MultipleShootingNlp& nlp, const Eigen::VectorXd& z) {
  Eigen::VectorXd g(nlp.num_variables());
  nlp.cost_gradient(z.data(), g.data());
  return g;
}

Eigen::VectorXd constraints(const MultipleShootingNlp& nlp, const Eigen::VectorXd& z) {
  Eigen::VectorXd g(nlp.num_constraints());
  nlp.constraints(z.data(), g.data());
  return g;
}

// Gradient of the Lagrangian sigma f + lambda' g, from the analytic gradient and Jacobian.
Eigen::VectorXd lagrangian_gradient(const MultipleShootingNlp& nlp, const Eigen::VectorXd& z,
                                    double sigma, const Eigen::VectorXd& lambda) {
  return sigma * gradient(nlp, z) + dense_jacobian(nlp, z).transpose() * lambda;
}

struct Case {
  Integrator integ;
  EffortTerm effort;
};
class NlpDerivatives : public ::testing::TestWithParam<Case> {};

TEST_P(NlpDerivatives, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(kSeed);
  for (int trial = 0; trial < 5; ++trial) {
    auto p = make_problem(6, GetParam().integ, GetParam().effort, &rng);
    const Eigen::VectorXd z = random_z(*p->nlp, &rng);
    const Eigen::VectorXd g = gradient(*p->nlp, z);
    const double h = 1e-6;
    for (int i = 0; i < z.size(); ++i) {
      Eigen::VectorXd zp = z, zm = z;
      zp[i] += h;
      zm[i] -= h;
      const double fd = (p->nlp->cost(zp.data()) - p->nlp->cost(zm.data())) / (2 * h);
      EXPECT_NEAR(g[i], fd, 1e-6 * (1.0 + std::abs(fd))) << "trial " << trial << " z[" << i << "]";
    }
  }
}

TEST_P(NlpDerivatives, JacobianMatchesFiniteDifferences) {
  std::mt19937 rng(kSeed + 1);
  for (int trial = 0; trial < 5; ++trial) {
    auto p = make_problem(6, GetParam().integ, GetParam().effort, &rng);
    const Eigen::VectorXd z = random_z(*p->nlp, &rng);
    const Eigen::MatrixXd J = dense_jacobian(*p->nlp, z);
    const double h = 1e-6;
    for (int i = 0; i < z.size(); ++i) {
      Eigen::VectorXd zp = z, zm = z;
      zp[i] += h;
      zm[i] -= h;
      const Eigen::VectorXd fd = (constraints(*p->nlp, zp) - constraints(*p->nlp, zm)) / (2 * h);
      EXPECT_LT((J.col(i) - fd).lpNorm<Eigen::Infinity>(), 1e-8 * (1.0 + fd.lpNorm<Eigen::Infinity>()))
          << "trial " << trial << " column " << i;
    }
  }
}

TEST_P(NlpDerivatives, ExactHessianMatchesFiniteDifferencesOfLagrangianGradient) {
  std::mt19937 rng(kSeed + 2);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 4; ++trial) {
    auto p = make_problem(5, GetParam().integ, GetParam().effort, &rng);
    const Eigen::VectorXd z = random_z(*p->nlp, &rng);
    Eigen::VectorXd lambda(p->nlp->num_constraints());
    for (int i = 0; i < lambda.size(); ++i) lambda[i] = 3.0 * U(rng);
    const double sigma = 0.7;
    const Eigen::MatrixXd H =
        dense_hessian(*p->nlp, MultipleShootingNlp::HessianKind::kExact, z, sigma, lambda);
    const double h = 1e-6;
    for (int i = 0; i < z.size(); ++i) {
      Eigen::VectorXd zp = z, zm = z;
      zp[i] += h;
      zm[i] -= h;
      const Eigen::VectorXd fd = (lagrangian_gradient(*p->nlp, zp, sigma, lambda) -
                                  lagrangian_gradient(*p->nlp, zm, sigma, lambda)) /
                                 (2 * h);
      EXPECT_LT((H.col(i) - fd).lpNorm<Eigen::Infinity>(),
                1e-7 * (1.0 + fd.lpNorm<Eigen::Infinity>()))
          << "trial " << trial << " column " << i;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(All, NlpDerivatives,
                         ::testing::Values(Case{Integrator::kEuler, EffortTerm::kAbsolute},
                                           Case{Integrator::kEuler, EffortTerm::kDeviation},
                                           Case{Integrator::kRk4, EffortTerm::kAbsolute},
                                           Case{Integrator::kRk4, EffortTerm::kDeviation}));

// Where every cost residual vanishes and the multipliers are zero, the exact Hessian of the
// Lagrangian is J'J, which is what the Gauss-Newton mode returns; elsewhere GN stays PSD.
TEST(Nlp, GaussNewtonIsExactAtZeroResidualAndPositiveSemidefinite) {
  std::mt19937 rng(kSeed + 3);
  auto p = make_problem(6, Integrator::kEuler, EffortTerm::kDeviation, &rng);
  const Eigen::VectorXd z = random_z(*p->nlp, &rng);
  const int N = p->nlp->horizon();
  OcpInput in = p->in;
  for (int k = 0; k <= N; ++k) {
    const Pose x(z[5 * k], z[5 * k + 1], z[5 * k + 2]);
    const int ku = std::min(k, N - 1);
    const WheelSpeeds u(z[5 * ku + 3], z[5 * ku + 4]);
    in.ref.pose[k] = x;
    in.ref.rate[k] = p->model.rate(x, u);
    in.ref.u_ff[k] = u;
  }
  p->nlp->set_input(in);
  EXPECT_NEAR(p->nlp->cost(z.data()), 0.0, 1e-20);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(p->nlp->num_constraints());
  const Eigen::MatrixXd He =
      dense_hessian(*p->nlp, MultipleShootingNlp::HessianKind::kExact, z, 1.3, zero);
  const Eigen::MatrixXd Hg =
      dense_hessian(*p->nlp, MultipleShootingNlp::HessianKind::kGaussNewton, z, 1.3, zero);
  EXPECT_LT((He - Hg).lpNorm<Eigen::Infinity>(), 1e-10);
  EXPECT_GT(Hg.lpNorm<Eigen::Infinity>(), 1.0);  // not trivially zero

  // At a random point with random multipliers GN differs from exact but stays PSD.
  p->nlp->set_input(p->in);
  Eigen::VectorXd lambda = Eigen::VectorXd::Constant(p->nlp->num_constraints(), 2.0);
  const Eigen::MatrixXd Hg2 =
      dense_hessian(*p->nlp, MultipleShootingNlp::HessianKind::kGaussNewton, z, 1.0, lambda);
  const Eigen::MatrixXd He2 =
      dense_hessian(*p->nlp, MultipleShootingNlp::HessianKind::kExact, z, 1.0, lambda);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hg2);
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-9);
  EXPECT_GT((He2 - Hg2).lpNorm<Eigen::Infinity>(), 1e-3);
}

TEST(Nlp, SparsityStructuresAreValidAndDuplicateFree) {
  Model model{PlatformParams{}};
  OcpParams params;  // the paper's N = 30
  MultipleShootingNlp nlp(model, params);
  EXPECT_EQ(nlp.num_variables(), 5 * 30 + 3);
  EXPECT_EQ(nlp.num_constraints(), 5 + 3 * 30 + 2 * 29);
  {
    std::vector<int> r(nlp.jacobian_nnz()), c(nlp.jacobian_nnz());
    nlp.jacobian_structure(r.data(), c.data());
    std::set<std::pair<int, int>> seen;
    for (size_t i = 0; i < r.size(); ++i) {
      ASSERT_GE(r[i], 0);
      ASSERT_LT(r[i], nlp.num_constraints());
      ASSERT_GE(c[i], 0);
      ASSERT_LT(c[i], nlp.num_variables());
      EXPECT_TRUE(seen.insert({r[i], c[i]}).second) << "duplicate " << r[i] << "," << c[i];
    }
  }
  {
    std::vector<int> r(nlp.hessian_nnz()), c(nlp.hessian_nnz());
    nlp.hessian_structure(r.data(), c.data());
    std::set<std::pair<int, int>> seen;
    for (size_t i = 0; i < r.size(); ++i) {
      ASSERT_GE(c[i], 0);
      ASSERT_LT(r[i], nlp.num_variables());
      EXPECT_LE(c[i], r[i]) << "not lower triangle";
      EXPECT_TRUE(seen.insert({r[i], c[i]}).second) << "duplicate " << r[i] << "," << c[i];
    }
  }
}

TEST(Nlp, BoundsFollowTheParametersAndLeaveThePinnedStageFree) {
  Model model{PlatformParams{}};
  OcpParams params;
  params.horizon = 4;
  params.x_min = Vec3(-5, -6, -7);
  params.x_max = Vec3(5, 6, 7);
  MultipleShootingNlp nlp(model, params);
  std::vector<double> zl(nlp.num_variables()), zu(nlp.num_variables()), gl(nlp.num_constraints()),
      gu(nlp.num_constraints());
  nlp.bounds(zl.data(), zu.data(), gl.data(), gu.data());
  for (int i = 0; i < 5; ++i) {  // x_0, u_0: pinned by their equalities
    EXPECT_TRUE(std::isinf(zl[i]) && zl[i] < 0);
    EXPECT_TRUE(std::isinf(zu[i]) && zu[i] > 0);
  }
  for (int k = 1; k <= 4; ++k)
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(zl[5 * k + i], params.x_min[i]);
      EXPECT_EQ(zu[5 * k + i], params.x_max[i]);
    }
  for (int k = 1; k < 4; ++k)
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(zl[5 * k + 3 + i], params.u_min[i]);
      EXPECT_EQ(zu[5 * k + 3 + i], params.u_max[i]);
    }
  const int neq = 5 + 3 * 4;
  for (int i = 0; i < neq; ++i) EXPECT_TRUE(gl[i] == 0.0 && gu[i] == 0.0);
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(gl[neq + 2 * k + i], params.du_min[i]);
      EXPECT_EQ(gu[neq + 2 * k + i], params.du_max[i]);
    }
}

// A simulated trajectory from (x0, u0) satisfies every equality, and its rate rows are the
// finite differences of consecutive controls.
TEST(Nlp, SimulatedTrajectoryIsFeasible) {
  Model model{PlatformParams{}};
  OcpParams params;
  params.horizon = 10;
  MultipleShootingNlp nlp(model, params);
  OcpInput in;
  in.ref.resize(10);
  in.x0 = Pose(1.0, -2.0, 0.3);
  in.u0 = WheelSpeeds(0.4, 0.35);
  nlp.set_input(in);
  Plan plan;
  plan.resize(10);
  plan.x[0] = in.x0;
  for (int k = 0; k < 10; ++k) {
    plan.u[k] = in.u0 + WheelSpeeds(0.01 * k, -0.005 * k);
    plan.x[k + 1] = model.step(params.integrator, plan.x[k], plan.u[k], params.stage_dt_s);
  }
  std::vector<double> z(nlp.num_variables()), g(nlp.num_constraints());
  nlp.plan_to_z(plan, z.data());
  nlp.constraints(z.data(), g.data());
  const int neq = 5 + 3 * 10;
  for (int i = 0; i < neq; ++i) EXPECT_NEAR(g[i], 0.0, 1e-12) << i;
  for (int k = 0; k < 9; ++k) {
    EXPECT_NEAR(g[neq + 2 * k], 0.1, 1e-9);
    EXPECT_NEAR(g[neq + 2 * k + 1], -0.05, 1e-9);
  }
  Plan back;
  nlp.z_to_plan(z.data(), &back);
  for (int k = 0; k <= 10; ++k) EXPECT_EQ(back.x[k], plan.x[k]);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(back.u[k], plan.u[k]);
}

// The terminal cost counts twice (J = 1/2 sum L_k + L_N): scaling QxN by 2 equals doubling it.
TEST(Nlp, TerminalCostHasWeightOneAndStageCostOneHalf) {
  Model model{PlatformParams{}};
  OcpParams params;
  params.horizon = 3;
  params.q_rate = Vec3::Zero();
  params.q_rate_terminal = Vec3::Zero();
  params.r_effort = Vec2::Zero();
  MultipleShootingNlp nlp(model, params);
  OcpInput in;
  in.ref.resize(3);
  nlp.set_input(in);
  std::vector<double> z(nlp.num_variables(), 0.0);
  z[5 * 1] = 1.0;  // x_1 off by 1 m in px: 1/2 * 20 * 1
  z[5 * 3] = 2.0;  // x_N off by 2 m in px: 20 * 4
  EXPECT_NEAR(nlp.cost(z.data()), 10.0 + 80.0, 1e-12);
  z[0] = 100.0;  // x_0 is not in the cost
  EXPECT_NEAR(nlp.cost(z.data()), 90.0, 1e-12);
}

TEST(Plan, ShiftInterpolatesLinearlyAndExtrapolatesTheTail) {
  const int N = 5;
  const double dt = 0.1;
  Plan p;
  p.resize(N);
  for (int k = 0; k <= N; ++k) p.x[k] = Pose(1.0 * k, 2.0 * k, 0.1 * k * k);
  for (int k = 0; k < N; ++k) p.u[k] = WheelSpeeds(0.1 + 0.05 * k, 0.5);
  Plan q = p;
  q.shift(0.025, dt);  // a quarter stage
  for (int k = 0; k < N; ++k) {
    EXPECT_NEAR(q.x[k][0], k + 0.25, 1e-12);
    EXPECT_NEAR(q.x[k][2], 0.75 * 0.1 * k * k + 0.25 * 0.1 * (k + 1) * (k + 1), 1e-12);
  }
  EXPECT_NEAR(q.x[N][0], N + 0.25, 1e-12);  // tail continues the last segment
  EXPECT_NEAR(q.x[N][2], 0.1 * N * N + 0.25 * 0.1 * (N * N - (N - 1) * (N - 1)), 1e-12);
  for (int k = 0; k + 1 < N; ++k) EXPECT_NEAR(q.u[k][0], 0.1 + 0.05 * (k + 0.25), 1e-12);
  EXPECT_NEAR(q.u[N - 1][0], 0.1 + 0.05 * (N - 1 + 0.25), 1e-12);  // control continues
  EXPECT_NEAR(q.u[N - 1][1], 0.5, 1e-12);

  Plan w = p;
  w.shift(2 * dt, dt);  // whole stages move by index
  for (int k = 0; k + 2 <= N; ++k) EXPECT_NEAR((w.x[k] - p.x[k + 2]).norm(), 0.0, 1e-12);
  EXPECT_TRUE(w.all_finite());

  Plan z = p;
  z.shift(0.0, dt);  // no-op
  z.shift(-1.0, dt);
  for (int k = 0; k <= N; ++k) EXPECT_EQ(z.x[k], p.x[k]);
  z.x[2][1] = std::nan("");
  EXPECT_FALSE(z.all_finite());
}

TEST(OcpParams, ValidationNamesTheKey) {
  std::string e;
  OcpParams ok;
  EXPECT_TRUE(ok.IsValid(&e)) << e;
  OcpParams p = ok;
  p.u_max[0] = 0.05;
  EXPECT_FALSE(p.IsValid(&e));
  EXPECT_NE(e.find("ocp.u_max[0]: must be > u_min"), std::string::npos) << e;
  p = ok;
  p.horizon = 1;
  EXPECT_FALSE(p.IsValid(&e));
  EXPECT_NE(e.find("ocp.horizon"), std::string::npos) << e;
  p = ok;
  p.q_rate[2] = -1;
  EXPECT_FALSE(p.IsValid(&e));
  EXPECT_NE(e.find("ocp.q_rate[2]"), std::string::npos) << e;
  p = ok;
  p.du_max[1] = std::nan("");
  EXPECT_FALSE(p.IsValid(&e));
  EXPECT_NE(e.find("ocp.du_max[1]"), std::string::npos) << e;
  p = ok;
  p.stage_dt_s = 0;
  EXPECT_FALSE(p.IsValid(&e));
  EXPECT_NE(e.find("ocp.stage_dt_s"), std::string::npos) << e;
  p = ok;
  p.x_min[1] = 3;
  p.x_max[1] = 2;
  EXPECT_FALSE(p.IsValid(&e));
  EXPECT_NE(e.find("ocp.x_max[1]"), std::string::npos) << e;
}

}  // namespace
}  // namespace skid
