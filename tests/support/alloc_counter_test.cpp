// Self-test of the shared allocation counter: each replaced function is counted exactly once per
// call, under its own kind, so a no-allocation test that reads 0 has really seen every path.
#include <gtest/gtest.h>
#include <malloc.h>

#include <Eigen/Dense>
#include <cstdlib>
#include <functional>
#include <new>
#include <string>
#include <vector>

#include "support/alloc_counter.hpp"

namespace skid::test {
namespace {

// Results go through a volatile sink so that the compiler cannot elide an allocation/free pair.
void* volatile g_sink = nullptr;
// Called through a volatile pointer: GCC turns realloc(nullptr, n) into malloc(n) otherwise.
void* (*volatile g_realloc)(void*, std::size_t) = &std::realloc;

struct Case {
  AllocKind kind;
  std::function<void*()> alloc;
  std::function<void(void*)> release;
};

TEST(AllocCounter, CountsEachFunctionOnceUnderItsOwnKind) {
  const std::align_val_t al{64};
  const std::vector<Case> cases = {
      {AllocKind::kNew, [] { return ::operator new(24); }, [](void* p) { ::operator delete(p); }},
      {AllocKind::kNewArray, [] { return ::operator new[](24); }, [](void* p) { ::operator delete[](p); }},
      {AllocKind::kNewNothrow, [] { return ::operator new(24, std::nothrow); },
       [](void* p) { ::operator delete(p, std::nothrow); }},
      {AllocKind::kNewArrayNothrow, [] { return ::operator new[](24, std::nothrow); },
       [](void* p) { ::operator delete[](p, std::nothrow); }},
      {AllocKind::kNewAligned, [al] { return ::operator new(24, al); },
       [al](void* p) { ::operator delete(p, al); }},
      {AllocKind::kNewArrayAligned, [al] { return ::operator new[](24, al); },
       [al](void* p) { ::operator delete[](p, al); }},
      {AllocKind::kNewAlignedNothrow, [al] { return ::operator new(24, al, std::nothrow); },
       [al](void* p) { ::operator delete(p, al, std::nothrow); }},
      {AllocKind::kNewArrayAlignedNothrow, [al] { return ::operator new[](24, al, std::nothrow); },
       [al](void* p) { ::operator delete[](p, al, std::nothrow); }},
      {AllocKind::kMalloc, [] { return std::malloc(24); }, [](void* p) { std::free(p); }},
      {AllocKind::kCalloc, [] { return std::calloc(3, 8); }, [](void* p) { std::free(p); }},
      {AllocKind::kRealloc, [] { return g_realloc(nullptr, 24); }, [](void* p) { std::free(p); }},
      {AllocKind::kAlignedAlloc, [] { return aligned_alloc(64, 128); }, [](void* p) { std::free(p); }},
      {AllocKind::kPosixMemalign,
       [] {
         void* p = nullptr;
         return posix_memalign(&p, 64, 24) == 0 ? p : nullptr;
       },
       [](void* p) { std::free(p); }},
      {AllocKind::kMemalign, [] { return memalign(64, 24); }, [](void* p) { std::free(p); }},
      {AllocKind::kValloc, [] { return valloc(24); }, [](void* p) { std::free(p); }},
      {AllocKind::kPvalloc, [] { return pvalloc(24); }, [](void* p) { std::free(p); }},
  };
  ASSERT_EQ(cases.size(), static_cast<std::size_t>(AllocKind::kCount)) << "a kind without a case";
  for (const Case& c : cases) {
    const long kind_before = allocations(c.kind), all_before = allocations();
    const long frees_before = deallocations();
    g_sink = c.alloc();
    const long kind_after = allocations(c.kind), all_after = allocations();
    ASSERT_NE(g_sink, nullptr) << to_string(c.kind);
    c.release(g_sink);
    g_sink = nullptr;
    const long freed = deallocations() - frees_before;
    EXPECT_EQ(kind_after - kind_before, 1) << to_string(c.kind);
    EXPECT_EQ(all_after - all_before, 1) << to_string(c.kind) << " counted under another kind too";
    EXPECT_EQ(freed, 1) << "release of " << to_string(c.kind);
  }
}

TEST(AllocCounter, AlignedFormsReturnAlignedMemory) {
  void* p = ::operator new(40, std::align_val_t{256});
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % 256, 0u);
  ::operator delete(p, std::align_val_t{256});
  void* q = nullptr;
  ASSERT_EQ(posix_memalign(&q, 128, 8), 0);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(q) % 128, 0u);
  std::free(q);
  void* bad = nullptr;
  EXPECT_NE(posix_memalign(&bad, 3, 8), 0) << "alignment not a power of two";
}

// The faults the no-allocation tests must catch: a container, an Eigen vector, a C buffer.
TEST(AllocCounter, ScopeSeesLibraryAllocations) {
  {
    AllocationScope s;
    Eigen::VectorXd v(32);
    g_sink = v.data();
    EXPECT_GE(s.count(), 1) << "Eigen::VectorXd(32)";
  }
  {
    AllocationScope s;
    std::vector<double> v(100);
    g_sink = v.data();
    EXPECT_EQ(s.count(), 1) << "std::vector(100)";
  }
  {
    AllocationScope s;
    std::string str(200, 'x');
    g_sink = &str[0];
    EXPECT_EQ(s.count(), 1) << "std::string(200)";
  }
  {
    AllocationScope s;
    g_sink = std::malloc(256);
    std::free(g_sink);
    EXPECT_EQ(s.count(), 1) << "malloc(256)";
  }
  AllocationScope none;
  volatile double x = 1.0;
  for (int i = 0; i < 1000; ++i) x = x * 1.0001;
  EXPECT_EQ(none.count(), 0);
}

}  // namespace
}  // namespace skid::test
