// No heap allocation in the real-time path of the rti backend: the shared allocation counter
// (tests/support/alloc_counter.hpp: every operator new and the malloc family) during many
// shift() + solve() calls.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>
#include <random>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/rti.hpp"
#include "support/alloc_counter.hpp"

namespace {

using namespace skid;

TEST(RtiAlloc, CountingHooksSeeAllocations) {
  const long news_before = test::allocations(test::AllocKind::kNew);
  test::AllocationScope scope;
  std::vector<double>* volatile v = new std::vector<double>(100);  // volatile: not elided
  void* volatile m = std::malloc(64);
  const long n = scope.count();
  const long news = test::allocations(test::AllocKind::kNew) - news_before;
  delete v;
  std::free(m);
  EXPECT_EQ(n, 3) << news << " from operator new";  // the vector object, its buffer, the malloc
}

TEST(RtiAlloc, NoAllocationInSolveAndShift) {
  Model model{PlatformParams{}};
  OcpParams ocp;
  SolverParams sp;
  std::string err;
  auto rti = make_rti_solver(model, ocp, sp, &err);
  ASSERT_TRUE(rti) << err;

  // Reference: an arc at 0.3 m/s turning at 0.04 rad/s; the plant is the model at 1 kHz.
  OcpInput in;
  in.ref.resize(ocp.horizon);
  const double v = 0.3, w = 0.04, cycle_s = 0.001;
  auto fill_ref = [&](double t) {
    for (int k = 0; k <= ocp.horizon; ++k) {
      const double tk = t + k * ocp.stage_dt_s, a = w * tk;
      in.ref.pose[k] = Pose(v / w * std::sin(a), v / w * (1.0 - std::cos(a)), a);
      in.ref.rate[k] = Vec3(v * std::cos(a), v * std::sin(a), w);
      in.ref.u_ff[k] = model.wheel_speeds(v, w);
    }
  };
  fill_ref(0.0);
  in.x0 = Pose(0.1, -0.2, 0.05);
  in.u0 = WheelSpeeds(0.3, 0.3);
  Plan guess;
  guess.resize(ocp.horizon);
  for (int k = 0; k <= ocp.horizon; ++k) {
    guess.x[k] = in.ref.pose[k];
    if (k < ocp.horizon) guess.u[k] = in.u0;
  }
  rti->reset(guess);
  ASSERT_TRUE(rti->solve(in, true).usable());

  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.002);
  Pose x = in.x0;
  long usable = 0;
  const int cycles = 5000;
  test::AllocationScope scope;
  for (int c = 1; c <= cycles; ++c) {
    const WheelSpeeds u = rti->plan().u[1];
    x = model.step(Integrator::kEuler, x, u, cycle_s);
    rti->shift(cycle_s);
    fill_ref(c * cycle_s);
    in.x0 = x + Pose(noise(rng), noise(rng), 0.1 * noise(rng));
    in.u0 = u;
    usable += rti->solve(in, false).usable();
    if (c % 1000 == 0) usable += rti->solve(in, true).usable() ? 0 : -1000000;  // converged too
  }
  EXPECT_EQ(scope.count(), 0);
  EXPECT_EQ(usable, cycles);
}

}  // namespace
