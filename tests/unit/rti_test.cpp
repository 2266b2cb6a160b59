// The SQP-RTI backend against Ipopt on the same NLP (random states and references, fixed seed),
// and its bounds along a simulated run.
#include <gtest/gtest.h>

#include <random>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/rti.hpp"
#include "skid/solver.hpp"
#include "support/ocp_cases.hpp"

namespace {

using namespace skid;

struct Case {
  OcpInput in;
  Plan guess;
};

// A random reference arc (tests/support/ocp_cases.hpp) and a guess that holds the measured speeds.
Case random_case(const Model& model, const OcpParams& ocp, std::mt19937* rng) {
  Case c;
  c.in = test::random_arc_input(model, ocp, rng);
  c.guess = test::hold_measured_guess(model, ocp, c.in);
  return c;
}

double max_rate(const Plan& p, double dt, const OcpParams& ocp, double* over) {
  double m = 0.0;
  *over = -1e300;
  for (size_t k = 0; k + 1 < p.u.size(); ++k) {
    const Vec2 r = (p.u[k + 1] - p.u[k]) / dt;
    m = std::max(m, r.cwiseAbs().maxCoeff());
    *over = std::max({*over, (r - ocp.du_max).maxCoeff(), (ocp.du_min - r).maxCoeff()});
  }
  return m;
}

class RtiVsIpopt : public ::testing::TestWithParam<EffortTerm> {};

TEST_P(RtiVsIpopt, ConvergedSolutionMatchesIpopt) {
  Model model{PlatformParams{}};
  OcpParams ocp;
  ocp.effort = GetParam();
  SolverParams sp;
  sp.common.tol = 1e-10;
  sp.common.max_iter_init = 300;
  sp.ipopt.hessian = HessianMode::kExact;
  // Ipopt relaxes bounds by 1e-8 by default, which moves an active-bound solution by as much.
  sp.ipopt.options["bound_relax_factor"] = "0";
  std::string err;
  auto ipopt = make_ipopt_solver(model, ocp, sp, &err);
  ASSERT_TRUE(ipopt) << err;
  SolverParams rp = sp;
  rp.rti.qp_tol_init = 1e-10;
  rp.rti.qp_max_iter = 50;
  auto rti = make_rti_solver(model, ocp, rp, &err);
  ASSERT_TRUE(rti) << err;
  std::mt19937 rng(GetParam() == EffortTerm::kAbsolute ? 2024 : 2025);
  int active_cases = 0;
  double worst_u = 0.0, worst_x = 0.0, worst_obj = 0.0;
  for (int trial = 0; trial < 25; ++trial) {
    const Case c = random_case(model, ocp, &rng);
    ipopt->reset(c.guess);
    rti->reset(c.guess);
    const SolveSummary si = ipopt->solve(c.in, true);
    const SolveSummary sr = rti->solve(c.in, true);
    ASSERT_EQ(si.status, SolveStatus::kConverged) << trial << " " << si.BriefReport();
    ASSERT_EQ(sr.status, SolveStatus::kConverged) << trial << " " << sr.BriefReport();
    const Plan& pi = ipopt->plan();
    const Plan& pr = rti->plan();
    double du = 0.0, dx = 0.0;
    bool active = false;
    for (int k = 0; k <= ocp.horizon; ++k) {
      dx = std::max(dx, (pi.x[k] - pr.x[k]).lpNorm<Eigen::Infinity>());
      if (k < ocp.horizon) {
        du = std::max(du, (pi.u[k] - pr.u[k]).lpNorm<Eigen::Infinity>());
        active = active || (pr.u[k] - ocp.u_min).minCoeff() < 1e-6 ||
                 (ocp.u_max - pr.u[k]).minCoeff() < 1e-6;
      }
    }
    double over = 0.0;
    const double rate = max_rate(pr, ocp.stage_dt_s, ocp, &over);
    active = active || rate > ocp.du_max[0] - 1e-6;
    active_cases += active;
    worst_u = std::max(worst_u, du);
    worst_x = std::max(worst_x, dx);
    worst_obj = std::max(worst_obj, std::abs(si.objective - sr.objective) / (1.0 + si.objective));
    // Tolerances: both stop at 1e-10; the plans differ most where the cost is nearly flat next
    // to a chain of active acceleration bounds, at objective changes ~1e-9. Measured worst over
    // the trials: |du| 2.5e-5 rad/s, |dx| 5.8e-7 m (|u|_R; 3.3e-7 / 9.9e-9 with the deviation
    // term); bounds 2.4x and 3.4x.
    EXPECT_LT(du, 6e-5) << "trial " << trial;
    EXPECT_LT(dx, 2e-6) << "trial " << trial;
    EXPECT_NEAR(sr.objective, si.objective, 1e-8 * (1.0 + si.objective)) << trial;
    EXPECT_LT(sr.constraint_violation, 1e-9) << trial;
    EXPECT_LT(over, 1e-9) << trial;
  }
  // The random cases do reach the wheel-speed or acceleration bounds.
  EXPECT_GE(active_cases, 5);
  std::printf("worst |du| %.3g rad/s, |dx| %.3g m, rel objective %.3g, %d cases with active bounds\n",
              worst_u, worst_x, worst_obj, active_cases);
}

INSTANTIATE_TEST_SUITE_P(Effort, RtiVsIpopt,
                         ::testing::Values(EffortTerm::kAbsolute, EffortTerm::kDeviation));

TEST(Rti, RealTimeStepsKeepBoundsAndTrackConvergedSolution) {
  Model model{PlatformParams{}};
  OcpParams ocp;
  // The absolute effort term (the paper's) and rate weights of 2 (docs/velocity.md, "absolute,
  // q_rate 2"): the set-up this test's bounds are set for, not the defaults.
  ocp.effort = EffortTerm::kAbsolute;
  ocp.q_rate = ocp.q_rate_terminal = Vec3(2.0, 2.0, 2.0);
  SolverParams sp;
  std::string err;
  auto rti = make_rti_solver(model, ocp, sp, &err);
  ASSERT_TRUE(rti) << err;
  std::mt19937 rng(99);
  Case c = random_case(model, ocp, &rng);
  rti->reset(c.guess);
  ASSERT_EQ(rti->solve(c.in, true).status, SolveStatus::kConverged);
  const double cycle_s = 0.001;
  Pose x = c.in.x0;
  WheelSpeeds u = c.in.u0;
  int usable = 0;
  for (int cycle = 0; cycle < 3000; ++cycle) {
    // Plant = the model at 1 kHz driven by the command u*_1 of the previous cycle.
    const WheelSpeeds cmd = rti->plan().u[1];
    u = cmd;
    x = model.step(Integrator::kEuler, x, u, cycle_s);
    rti->shift(cycle_s);
    for (int k = 0; k <= ocp.horizon; ++k) {  // reference moves with time
      c.in.ref.pose[k] += cycle_s * c.in.ref.rate[k];
      c.in.ref.rate[k] = Vec3(c.in.ref.rate[k].head<2>().norm() * std::cos(c.in.ref.pose[k][2]),
                              c.in.ref.rate[k].head<2>().norm() * std::sin(c.in.ref.pose[k][2]),
                              c.in.ref.rate[k][2]);
    }
    c.in.x0 = x;
    c.in.u0 = u.cwiseMax(ocp.u_min).cwiseMin(ocp.u_max);
    const SolveSummary s = rti->solve(c.in, false);
    usable += s.usable();
    const Plan& p = rti->plan();
    for (int k = 0; k < ocp.horizon; ++k) {
      ASSERT_GE((p.u[k] - ocp.u_min).minCoeff(), -1e-12) << cycle << " " << k;
      ASSERT_LE((p.u[k] - ocp.u_max).maxCoeff(), 1e-12) << cycle << " " << k;
    }
    double over = 0.0;
    max_rate(p, ocp.stage_dt_s, ocp, &over);
    ASSERT_LT(over, 1e-6) << cycle;
    ASSERT_LT(s.constraint_violation, 1e-6) << cycle;
  }
  EXPECT_EQ(usable, 3000);
  // After 3 s of real-time iterations the plan is close to the converged solution.
  auto ref = make_rti_solver(model, ocp, sp, &err);
  ref->reset(rti->plan());
  ASSERT_EQ(ref->solve(c.in, true).status, SolveStatus::kConverged);
  double du = 0.0;
  for (int k = 0; k < ocp.horizon; ++k)
    du = std::max(du, (ref->plan().u[k] - rti->plan().u[k]).lpNorm<Eigen::Infinity>());
  EXPECT_LT(du, 1e-3);
}

// The real-time QP tolerance (qp_tol, default 1e-6) against a tight one: from the same converged
// plan, one real-time step after a disturbed measurement gives nearly the same plan.
TEST(Rti, RealTimeQpToleranceMovesThePlanLittle) {
  Model model{PlatformParams{}};
  OcpParams ocp;
  SolverParams loose;
  SolverParams tight = loose;
  tight.rti.qp_tol = 1e-11;
  tight.rti.qp_max_iter = 60;  // (also the start-up solve's budget: both converge, to qp_tol_init)
  std::string err;
  auto a = make_rti_solver(model, ocp, loose, &err);
  auto b = make_rti_solver(model, ocp, tight, &err);
  ASSERT_TRUE(a && b) << err;
  std::mt19937 rng(31);
  auto uni = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  double worst_u = 0.0, worst_x = 0.0, worst_cmd = 0.0, worst_over = -1.0;
  for (int trial = 0; trial < 25; ++trial) {
    Case c = random_case(model, ocp, &rng);
    a->reset(c.guess);
    b->reset(c.guess);
    ASSERT_EQ(a->solve(c.in, true).status, SolveStatus::kConverged);
    ASSERT_EQ(b->solve(c.in, true).status, SolveStatus::kConverged);
    a->shift(0.001);
    b->shift(0.001);
    c.in.x0 = a->plan().x[0] + Pose(uni(-0.05, 0.05), uni(-0.05, 0.05), uni(-0.02, 0.02));
    c.in.u0 = a->plan().u[0];
    const SolveSummary sa = a->solve(c.in, false), sb = b->solve(c.in, false);
    ASSERT_TRUE(sa.usable() && sb.usable()) << trial;
    worst_cmd = std::max(worst_cmd, (a->plan().u[1] - b->plan().u[1]).lpNorm<Eigen::Infinity>());
    for (int k = 0; k <= ocp.horizon; ++k) {
      worst_x = std::max(worst_x, (a->plan().x[k] - b->plan().x[k]).lpNorm<Eigen::Infinity>());
      if (k < ocp.horizon)
        worst_u = std::max(worst_u, (a->plan().u[k] - b->plan().u[k]).lpNorm<Eigen::Infinity>());
    }
    for (const Solver* sv : {a.get(), b.get()}) {  // bounds hold whatever the tolerance
      const Plan& p = sv->plan();
      double over = 0.0;
      max_rate(p, ocp.stage_dt_s, ocp, &over);
      worst_over = std::max(worst_over, over);
      for (int k = 0; k < ocp.horizon; ++k)
        worst_over = std::max({worst_over, (p.u[k] - ocp.u_max).maxCoeff(),
                               (ocp.u_min - p.u[k]).maxCoeff()});
    }
  }
  std::printf("qp_tol %.0e vs %.0e: worst difference of the command u_1 %.2e rad/s, of the plan "
              "|du| %.2e rad/s, |dx| %.2e m; worst bound excess %.2e\n", loose.rti.qp_tol, tight.rti.qp_tol,
              worst_cmd, worst_u, worst_x, worst_over);
  EXPECT_LT(worst_over, 1e-8);  // wheel speed [rad/s] and rate [rad/s^2] bounds, both plans
  EXPECT_GT(worst_u, 0.0);      // the tolerance reaches the real-time QP (else both are equal)
  // Bounds: above the differences the test prints (docs/results.md, "The real-time QP
  // tolerance"), the plan's most at its last stage, which the cost determines weakly.
  EXPECT_LT(worst_cmd, 3e-4);
  EXPECT_LT(worst_u, 3.5e-3);
  EXPECT_LT(worst_x, 1e-4);
}

TEST(Rti, BadInputAndSettings) {
  Model model{PlatformParams{}};
  OcpParams ocp;
  SolverParams sp;
  std::string err;
  sp.rti.qp_max_iter = 0;
  EXPECT_FALSE(make_rti_solver(model, ocp, sp, &err));
  EXPECT_NE(err.find("qp_max_iter"), std::string::npos) << err;
  sp = SolverParams();
  ocp.horizon = 1;
  EXPECT_FALSE(make_rti_solver(model, ocp, sp, &err));
  EXPECT_NE(err.find("horizon"), std::string::npos) << err;
  ocp = OcpParams();
  auto rti = make_rti_solver(model, ocp, sp, &err);
  ASSERT_TRUE(rti);
  std::mt19937 rng(5);
  Case c = random_case(model, ocp, &rng);
  rti->reset(c.guess);
  c.in.x0[1] = std::numeric_limits<double>::quiet_NaN();
  const SolveSummary s = rti->solve(c.in, false);
  EXPECT_EQ(s.status, SolveStatus::kNonFinite);
  EXPECT_FALSE(s.usable());
  EXPECT_TRUE(rti->plan().all_finite());  // the warm start is untouched
  c.in.x0[1] = 0.0;
  c.in.ref.rate[7][0] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(rti->solve(c.in, false).status, SolveStatus::kNonFinite);
  EXPECT_STREQ(rti->name(), "rti");
}

}  // namespace
