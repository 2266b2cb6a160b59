// No heap allocation in the real-time path of the rti backend: global operator new and
// malloc / calloc / realloc are counted in this executable during many shift() + solve() calls.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/rti.hpp"

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocs{0};
inline void count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

// glibc's own entry points, so that the hooks below can forward to them.
extern "C" void* __libc_malloc(size_t);
extern "C" void* __libc_calloc(size_t, size_t);
extern "C" void* __libc_realloc(void*, size_t);
extern "C" void* malloc(size_t n) {
  count();
  return __libc_malloc(n);
}
extern "C" void* calloc(size_t n, size_t m) {
  count();
  return __libc_calloc(n, m);
}
extern "C" void* realloc(void* p, size_t n) {
  count();
  return __libc_realloc(p, n);
}

void* operator new(std::size_t n) {
  count();
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  count();
  return __libc_malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  count();
  return __libc_malloc(n ? n : 1);
}
void* operator new(std::size_t n, std::align_val_t a) {
  count();
  void* p = nullptr;
  if (posix_memalign(&p, std::max<std::size_t>(static_cast<std::size_t>(a), sizeof(void*)), n ? n : 1))
    throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace {

using namespace skid;

TEST(RtiAlloc, CountingHooksSeeAllocations) {
  g_allocs = 0;
  g_counting = true;
  auto* v = new std::vector<double>(100);
  void* m = std::malloc(64);
  g_counting = false;
  delete v;
  std::free(m);
  EXPECT_GE(g_allocs.load(), 3);  // the vector object, its buffer, the malloc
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
  g_allocs = 0;
  g_counting = true;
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
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
  EXPECT_EQ(usable, cycles);
}

}  // namespace
