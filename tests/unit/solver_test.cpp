// Ipopt backend: convergence, feasibility, warm starts, Hessian modes, Ipopt's derivative checker,
// options and bad input.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "skid/solver.hpp"

namespace skid {
namespace {

// A circle traced by the model itself at constant wheel speeds u_c, sampled at t0 + k dt; the
// measured pose starts off the reference so the solver has work to do.
OcpInput circle_input(const Model& model, const OcpParams& ocp, double t0_s, Pose offset) {
  const WheelSpeeds u_c(0.55, 0.45);
  OcpInput in;
  in.ref.resize(ocp.horizon);
  // Exact circle: the model's rate is constant in the body frame.
  const Vec3 f0 = model.rate(Pose::Zero(), u_c);
  const double v = f0[0], w = f0[2];
  auto pose_at = [&](double t) { return Pose(v / w * std::sin(w * t), v / w * (1 - std::cos(w * t)), w * t); };
  for (int k = 0; k <= ocp.horizon; ++k) {
    const double t = t0_s + k * ocp.stage_dt_s;
    in.ref.pose[k] = pose_at(t);
    in.ref.rate[k] = model.rate(in.ref.pose[k], u_c);
    in.ref.u_ff[k] = u_c;
  }
  in.x0 = pose_at(t0_s) + offset;
  in.u0 = WheelSpeeds(0.5, 0.5);
  return in;
}

// Guess: the reference poses and its feed-forward, from the measured start.
Plan reference_guess(const OcpInput& in, int N) {
  Plan p;
  p.resize(N);
  const Pose d = in.x0 - in.ref.pose[0];
  for (int k = 0; k <= N; ++k) p.x[k] = in.ref.pose[k] + d;
  for (int k = 0; k < N; ++k) p.u[k] = in.ref.u_ff[k];
  p.u[0] = in.u0;
  return p;
}

double max_violation(const MultipleShootingNlp& nlp, const Plan& plan) {
  std::vector<double> z(nlp.num_variables()), g(nlp.num_constraints()), zl(z.size()),
      zu(z.size()), gl(g.size()), gu(g.size());
  nlp.plan_to_z(plan, z.data());
  nlp.constraints(z.data(), g.data());
  nlp.bounds(zl.data(), zu.data(), gl.data(), gu.data());
  double v = 0;
  for (size_t i = 0; i < g.size(); ++i) v = std::max({v, gl[i] - g[i], g[i] - gu[i]});
  for (size_t i = 0; i < z.size(); ++i) v = std::max({v, zl[i] - z[i], z[i] - zu[i]});
  return v;
}

struct Fixture {
  Model model{PlatformParams{}};
  OcpParams ocp;
  SolverParams sp;
  Fixture() { sp.backend = SolverBackend::kIpopt; }  // these are the Ipopt backend's tests
  std::unique_ptr<Solver> make(HessianMode h, std::string* e = nullptr) {
    sp.ipopt.hessian = h;
    std::string err;
    auto s = make_solver(model, ocp, sp, &err);
    if (e) *e = err;
    EXPECT_TRUE(s) << err;
    return s;
  }
};

class IpoptModes : public ::testing::TestWithParam<HessianMode> {};

TEST_P(IpoptModes, ConvergedSolveIsFeasibleAndWithinBounds) {
  Fixture f;
  auto s = f.make(GetParam());
  ASSERT_TRUE(s);
  const OcpInput in = circle_input(f.model, f.ocp, 3.0, Pose(0.3, -0.2, 0.1));
  s->reset(reference_guess(in, f.ocp.horizon));
  const SolveSummary sum = s->solve(in, true);
  EXPECT_EQ(sum.status, SolveStatus::kConverged) << sum.BriefReport();
  EXPECT_GT(sum.iterations, 1);
  EXPECT_LT(sum.constraint_violation, 1e-6);
  MultipleShootingNlp nlp(f.model, f.ocp);
  nlp.set_input(in);
  EXPECT_LT(max_violation(nlp, s->plan()), 1e-6);
  EXPECT_NEAR((s->plan().x[0] - in.x0).norm(), 0.0, 1e-8);
  EXPECT_NEAR((s->plan().u[0] - in.u0).norm(), 0.0, 1e-8);
  std::vector<double> z(nlp.num_variables());
  nlp.plan_to_z(s->plan(), z.data());
  EXPECT_NEAR(sum.objective, nlp.cost(z.data()), 1e-9 * (1 + sum.objective));
  for (int k = 1; k < f.ocp.horizon; ++k)
    for (int i = 0; i < 2; ++i) {
      EXPECT_GE(s->plan().u[k][i], f.ocp.u_min[i] - 1e-7);
      EXPECT_LE(s->plan().u[k][i], f.ocp.u_max[i] + 1e-7);
    }
}

// A warm-started real-time iteration at the converged solution leaves it there.
TEST_P(IpoptModes, WarmSingleIterationsStayAtTheSolution) {
  Fixture f;
  auto s = f.make(GetParam());
  ASSERT_TRUE(s);
  const OcpInput in = circle_input(f.model, f.ocp, 3.0, Pose(0.3, -0.2, 0.1));
  s->reset(reference_guess(in, f.ocp.horizon));
  ASSERT_EQ(s->solve(in, true).status, SolveStatus::kConverged);
  const Plan ref = s->plan();
  for (int i = 0; i < 5; ++i) {
    const SolveSummary sum = s->solve(in, false);
    EXPECT_TRUE(sum.usable()) << sum.BriefReport();
    EXPECT_LE(sum.iterations, f.sp.common.max_iter);
    // Measured in every mode: converged at the start point, no iteration taken.
    EXPECT_EQ(sum.status, SolveStatus::kConverged) << sum.BriefReport();
    EXPECT_EQ(sum.iterations, 0);
  }
  double dx = 0, du = 0;
  for (int k = 0; k <= f.ocp.horizon; ++k) dx = std::max(dx, (s->plan().x[k] - ref.x[k]).norm());
  for (int k = 0; k < f.ocp.horizon; ++k) du = std::max(du, (s->plan().u[k] - ref.u[k]).norm());
  EXPECT_LT(dx, 1e-4);
  EXPECT_LT(du, 1e-4);
}

// Real-time iterations with a moving reference (shifted warm start) track the converged answer.
TEST_P(IpoptModes, RealTimeIterationsFollowAMovingReference) {
  Fixture f;
  auto rt = f.make(GetParam());
  auto ref_solver = f.make(HessianMode::kExact);
  ASSERT_TRUE(rt && ref_solver);
  OcpInput in = circle_input(f.model, f.ocp, 0.0, Pose(0.05, 0.0, 0.0));
  rt->reset(reference_guess(in, f.ocp.horizon));
  ASSERT_EQ(rt->solve(in, true).status, SolveStatus::kConverged);
  const double cycle_s = 0.01;
  Pose x = in.x0;
  for (int c = 1; c <= 100; ++c) {
    // The platform follows the plan's first control exactly (model as plant).
    x = f.model.step(Integrator::kEuler, x, rt->plan().u[0], cycle_s);
    const WheelSpeeds u_applied = rt->plan().u[0] + (rt->plan().u[1] - rt->plan().u[0]) * 0.1;
    in = circle_input(f.model, f.ocp, c * cycle_s, Pose::Zero());
    in.x0 = x;
    in.u0 = u_applied;
    rt->shift(cycle_s);
    const SolveSummary sum = rt->solve(in, false);
    ASSERT_TRUE(sum.usable()) << c << ": " << sum.BriefReport();
    ASSERT_TRUE(rt->plan().all_finite());
  }
  ref_solver->reset(rt->plan());
  ASSERT_EQ(ref_solver->solve(in, true).status, SolveStatus::kConverged);
  double du = 0;
  for (int k = 1; k < f.ocp.horizon; ++k)
    du = std::max(du, (rt->plan().u[k] - ref_solver->plan().u[k]).lpNorm<Eigen::Infinity>());
  // Limited memory restarts its memory each call: looser than the exact modes.
  // Measured here (10 ms cycles): 0.0257 rad/s limited-memory, 3.25e-4 exact and Gauss-Newton;
  // bounds 1.55x and 2x.
  EXPECT_LT(du, GetParam() == HessianMode::kLimitedMemory ? 0.04 : 6.5e-4);
}

INSTANTIATE_TEST_SUITE_P(All, IpoptModes,
                         ::testing::Values(HessianMode::kLimitedMemory, HessianMode::kExact,
                                           HessianMode::kGaussNewton));

TEST(Ipopt, AllHessianModesConvergeToTheSameSolution) {
  Fixture f;
  // The absolute effort term (the paper's) and rate weights of 2 (docs/velocity.md, "absolute,
  // q_rate 2"): the set-up this test's bounds are set for, not the defaults.
  f.ocp.effort = EffortTerm::kAbsolute;
  f.ocp.q_rate = f.ocp.q_rate_terminal = Vec3(2.0, 2.0, 2.0);
  const OcpInput in = circle_input(f.model, f.ocp, 1.0, Pose(-0.2, 0.3, -0.05));
  Plan plans[3];
  int i = 0;
  for (HessianMode h : {HessianMode::kLimitedMemory, HessianMode::kExact, HessianMode::kGaussNewton}) {
    auto s = f.make(h);
    ASSERT_TRUE(s);
    s->reset(reference_guess(in, f.ocp.horizon));
    ASSERT_EQ(s->solve(in, true).status, SolveStatus::kConverged) << i;
    plans[i++] = s->plan();
  }
  for (int j = 1; j < 3; ++j)
    for (int k = 0; k < f.ocp.horizon; ++k) {
      EXPECT_LT((plans[j].u[k] - plans[0].u[k]).norm(), 1e-4) << j << " stage " << k;
      EXPECT_LT((plans[j].x[k] - plans[0].x[k]).norm(), 1e-4) << j << " stage " << k;
    }
}

// Ipopt's checker uses forward differences: with its default step 1e-8 the rounding error alone
// reaches 1e-5 here (relative to max(1, |value|)), at 1e-9 two dozen entries exceed 1e-5. At 1e-7
// the largest seen was 1.2e-5, a tenth of the default tolerance 1e-4 kept here; a wrong derivative
// is off by O(1). tests/ocp_test checks the same derivatives with central differences at 1e-7.
TEST(Ipopt, Rk4TranscriptionConvergesFeasible) {
  Fixture f;
  f.ocp.integrator = Integrator::kRk4;
  f.ocp.effort = EffortTerm::kDeviation;
  auto s = f.make(HessianMode::kExact);
  ASSERT_TRUE(s);
  const OcpInput in = circle_input(f.model, f.ocp, 2.0, Pose(0.2, 0.1, 0.05));
  s->reset(reference_guess(in, f.ocp.horizon));
  const SolveSummary sum = s->solve(in, true);
  EXPECT_EQ(sum.status, SolveStatus::kConverged) << sum.BriefReport();
  MultipleShootingNlp nlp(f.model, f.ocp);
  nlp.set_input(in);
  EXPECT_LT(max_violation(nlp, s->plan()), 1e-6);
  // Against an independent solver of the same transcription: the rti backend, converged.
  SolverParams rp = f.sp;
  rp.backend = SolverBackend::kRti;
  std::string err;
  auto rti = make_solver(f.model, f.ocp, rp, &err);
  ASSERT_TRUE(rti) << err;
  rti->reset(reference_guess(in, f.ocp.horizon));
  ASSERT_EQ(rti->solve(in, true).status, SolveStatus::kConverged);
  double du = 0, dx = 0;
  for (int k = 0; k <= f.ocp.horizon; ++k) {
    dx = std::max(dx, (rti->plan().x[k] - s->plan().x[k]).lpNorm<Eigen::Infinity>());
    if (k < f.ocp.horizon) du = std::max(du, (rti->plan().u[k] - s->plan().u[k]).lpNorm<Eigen::Infinity>());
  }
  // Measured: |du| 2.25e-4 rad/s, |dx| 3.8e-6 m; bounds 2.2x
  // and 2.7x.
  EXPECT_LT(du, 5e-4);
  EXPECT_LT(dx, 1e-5);
}

TEST(Ipopt, DerivativeCheckerFindsNoErrors) {
  for (EffortTerm effort : {EffortTerm::kAbsolute, EffortTerm::kDeviation}) {
    Fixture f;
    f.ocp.horizon = 8;
    f.ocp.effort = effort;
    const std::string path = std::string(SKID_BINARY_DIR) + "/ipopt_derivative_test_" +
                             std::to_string(static_cast<int>(effort)) + ".txt";
    std::remove(path.c_str());
    f.sp.ipopt.options = {{"derivative_test", "second-order"},
                          {"output_file", path},
                          {"file_print_level", "5"},
                          {"derivative_test_tol", "1e-4"}, {"derivative_test_perturbation", "1e-7"}};
    f.sp.common.max_iter_init = 1;
    auto s = f.make(HessianMode::kExact);
    ASSERT_TRUE(s);
    const OcpInput in = circle_input(f.model, f.ocp, 2.0, Pose(0.2, 0.1, 0.05));
    s->reset(reference_guess(in, f.ocp.horizon));
    s->solve(in, true);
    s.reset();  // closes the file journal
    std::ifstream file(path);
    ASSERT_TRUE(file.good()) << path;
    std::stringstream ss;
    ss << file.rdbuf();
    const std::string text = ss.str();
    EXPECT_NE(text.find("Starting derivative checker"), std::string::npos) << text.substr(0, 2000);
    EXPECT_NE(text.find("No errors detected by derivative checker."), std::string::npos)
        << text.substr(0, 4000);
  }
}

TEST(Ipopt, OptionsAreParsedByTypeAndUnknownOnesRejected) {
  Fixture f;
  std::string e;
  f.sp.ipopt.options = {{"max_cpu_time", "10"},          // numeric given as an integer literal
                        {"limited_memory_max_history", "4"},  // integer
                        {"linear_solver", "mumps"}};     // string
  EXPECT_TRUE(f.make(HessianMode::kLimitedMemory, &e)) << e;
  f.sp.ipopt.options = {{"no_such_option", "1"}};
  std::string err;
  EXPECT_FALSE(make_solver(f.model, f.ocp, f.sp, &err));
  EXPECT_NE(err.find("solver.ipopt.options.no_such_option"), std::string::npos) << err;
  f.sp.ipopt.options = {{"mu_strategy", "bogus"}};
  EXPECT_FALSE(make_solver(f.model, f.ocp, f.sp, &err));
  EXPECT_NE(err.find("mu_strategy"), std::string::npos) << err;
}

TEST(Ipopt, NonFiniteInputIsReportedAndKeepsTheWarmStart) {
  Fixture f;
  auto s = f.make(HessianMode::kExact);
  ASSERT_TRUE(s);
  OcpInput in = circle_input(f.model, f.ocp, 0.0, Pose(0.1, 0, 0));
  s->reset(reference_guess(in, f.ocp.horizon));
  ASSERT_EQ(s->solve(in, true).status, SolveStatus::kConverged);
  const Plan before = s->plan();
  OcpInput bad = in;
  bad.x0[1] = std::nan("");
  EXPECT_EQ(s->solve(bad, false).status, SolveStatus::kNonFinite);
  bad = in;
  bad.ref.rate[7][2] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(s->solve(bad, false).status, SolveStatus::kNonFinite);
  for (int k = 0; k < f.ocp.horizon; ++k) EXPECT_EQ(s->plan().u[k], before.u[k]);
  EXPECT_TRUE(s->solve(in, false).usable());
}

TEST(Solver, ParamsValidationAndFactory) {
  std::string e;
  SolverParams p;
  EXPECT_TRUE(p.IsValid(&e)) << e;
  p.common.max_iter = 0;
  EXPECT_FALSE(p.IsValid(&e));
  EXPECT_NE(e.find("solver.max_iter"), std::string::npos);
  p = SolverParams{};
  p.common.tol = -1;
  EXPECT_FALSE(p.IsValid(&e));
  EXPECT_NE(e.find("solver.tol"), std::string::npos);
  Model model{PlatformParams{}};
  OcpParams ocp;
  ocp.horizon = 0;
  EXPECT_FALSE(make_solver(model, ocp, SolverParams{}, &e));
  EXPECT_NE(e.find("ocp.horizon"), std::string::npos) << e;
  EXPECT_STREQ(to_string(SolveStatus::kIterationLimit), "iteration-limit");
  SolveSummary s;
  s.status = SolveStatus::kConverged;
  s.iterations = 7;
  EXPECT_NE(s.BriefReport().find("converged, 7 iterations"), std::string::npos) << s.BriefReport();
}

}  // namespace
}  // namespace skid
