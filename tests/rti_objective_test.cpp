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
#include "ocp_cases.hpp"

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
  // The weights this test's bounds were measured with (the defaults before docs/velocity.md).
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

}  // namespace
