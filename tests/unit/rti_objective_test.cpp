// The objective the rti backend reports: exact (the NLP's cost of the returned plan) after a
// converged solve, the Gauss-Newton model's prediction after a real-time step; the constraint
// violation is exact in both.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/rti.hpp"
#include "skid/solver.hpp"
#include "support/ocp_cases.hpp"

namespace {

using namespace skid;

// Max continuity defect |x_{k+1} - F(x_k, u_k)| of a plan.
double max_defect(const Model& model, const OcpParams& ocp, const Plan& p) {
  double d = 0.0;
  for (int k = 0; k < ocp.horizon; ++k)
    d = std::max(d, (p.x[k + 1] - model.step(ocp.integrator, p.x[k], p.u[k], ocp.stage_dt_s))
                        .lpNorm<Eigen::Infinity>());
  return d;
}

TEST(RtiObjective, ExactWhenConvergedPredictedInRealTimeSteps) {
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
  MultipleShootingNlp nlp(model, ocp);
  std::vector<double> z(nlp.num_variables());
  std::mt19937 rng(7);
  double worst_rt = 0.0, worst_defect_gap = 0.0;
  for (int trial = 0; trial < 5; ++trial) {
    OcpInput in = test::random_arc_input(model, ocp, &rng);
    const SolveSummary conv = rti->solve(in, true);
    ASSERT_EQ(conv.status, SolveStatus::kConverged) << trial;
    nlp.set_input(in);
    nlp.plan_to_z(rti->plan(), z.data());
    const double exact0 = nlp.cost(z.data());
    EXPECT_NEAR(conv.objective, exact0, 1e-12 * (1.0 + exact0)) << trial;
    Pose x = in.x0;
    for (int cycle = 0; cycle < 300; ++cycle) {
      // Plant = the model at 1 kHz with the previous command, a small kick every 100 cycles
      // so that the real-time steps are not all negligible.
      const WheelSpeeds u = rti->plan().u[1];
      x = model.step(Integrator::kEuler, x, u, 0.001);
      if (cycle % 100 == 50) x += Pose(0.02, -0.02, 0.01);
      rti->shift(0.001);
      in.x0 = x;
      in.u0 = u;
      const SolveSummary s = rti->solve(in, false);
      ASSERT_TRUE(s.usable()) << trial << " " << cycle;
      nlp.set_input(in);
      nlp.plan_to_z(rti->plan(), z.data());
      const double exact = nlp.cost(z.data());
      worst_rt = std::max(worst_rt, std::abs(s.objective - exact) / (1.0 + exact));
      // Measured worst 3.1e-5 (relative); bound 3x.
      ASSERT_NEAR(s.objective, exact, 1e-4 * (1.0 + exact)) << trial << " " << cycle;
      // The reported violation is the plan's own (continuity here: no bound is violated).
      const double d = max_defect(model, ocp, rti->plan());
      worst_defect_gap = std::max(worst_defect_gap, std::abs(s.constraint_violation - d));
      ASSERT_NEAR(s.constraint_violation, d, 1e-15) << trial << " " << cycle;  // measured gap 0
    }
  }
  std::printf("worst relative |predicted - exact| objective %.3g, violation gap %.3g\n", worst_rt,
              worst_defect_gap);
}

// The converged plan minimises the NLP's whole cost (MultipleShootingNlp::cost: the stages and
// the terminal term, skid/ocp.hpp), a reference that needs no other solver: along every
// control u_k (k >= 1) that no bound or rate constraint holds, the cost with the states
// re-simulated from x_1 (the plan stays continuous) has zero slope. A backend that optimises
// another cost (a dropped or mis-weighted term) converges to a plan with a slope there.
TEST(RtiObjective, ConvergedPlanIsStationaryForTheWholeCost) {
  Model model{PlatformParams{}};
  OcpParams ocp;
  SolverParams sp;
  std::string err;
  auto rti = make_rti_solver(model, ocp, sp, &err);
  ASSERT_TRUE(rti) << err;
  MultipleShootingNlp nlp(model, ocp);
  const int nz = nlp.num_variables(), ng = nlp.num_constraints();
  std::vector<double> z(nz), z_lo(nz), z_hi(nz), g(ng), g_lo(ng), g_hi(ng);
  // The cost of plan p's controls, its states re-simulated from x_1 (multiple shooting's
  // continuity holds exactly).
  auto cost = [&](Plan p) {
    for (int k = 1; k < ocp.horizon; ++k) p.x[k + 1] = model.step(ocp.integrator, p.x[k], p.u[k], ocp.stage_dt_s);
    nlp.plan_to_z(p, z.data());
    return nlp.cost(z.data());
  };
  std::mt19937 rng(11);
  constexpr double kH = 1e-5;      // central-difference step [rad/s]
  constexpr double kMargin = 1e-3; // a control this far inside its bounds (and rates) is free
  double worst = 0.0;
  int free_controls = 0;
  for (int trial = 0; trial < 5; ++trial) {
    const OcpInput in = test::random_arc_input(model, ocp, &rng);
    ASSERT_EQ(rti->solve(in, true).status, SolveStatus::kConverged) << trial;
    const Plan plan = rti->plan();
    nlp.set_input(in);
    nlp.bounds(z_lo.data(), z_hi.data(), g_lo.data(), g_hi.data());
    nlp.plan_to_z(plan, z.data());
    nlp.constraints(z.data(), g.data());
    const double j0 = cost(plan);
    auto inside = [&](double v, double lo, double hi, double m) { return v > lo + m && v < hi - m; };
    for (int k = 1; k < ocp.horizon; ++k) {
      for (int i = 0; i < 2; ++i) {
        const int zi = MultipleShootingNlp::u_index(k) + i;
        bool free = inside(z[zi], z_lo[zi], z_hi[zi], kMargin);
        for (const int rk : {k - 1, k}) {  // the rates into and out of u_k
          if (rk >= ocp.horizon - 1) continue;
          const int gi = nlp.rate_row(rk) + i;
          free = free && inside(g[gi], g_lo[gi], g_hi[gi], kMargin / ocp.stage_dt_s);
        }
        if (!free) continue;
        Plan up = plan, down = plan;
        up.u[k](i) += kH;
        down.u[k](i) -= kH;
        const double slope = (cost(up) - cost(down)) / (2.0 * kH);
        worst = std::max(worst, std::abs(slope) / (1.0 + j0));
        ++free_controls;
      }
    }
  }
  std::printf("[measured] %d free controls, worst slope of the whole cost %.3g (relative)\n",
              free_controls, worst);
  EXPECT_GT(free_controls, 50);  // measured 74 of 290: most controls sit on a bound or rate
  // Measured: 1.4e-7 (converged to tol 1e-6); 1.5e-2 with the terminal term dropped from the QP
  // (the plan then minimises the stages' cost only). The bound sits between, 100x from each.
  EXPECT_LT(worst, 1e-4);
}

}  // namespace
