// Replacement allocation functions for test binaries (see alloc_counter.hpp). Everything forwards
// to glibc's internal entry points, so nothing here recurses into the replaced functions.
#include "support/alloc_counter.hpp"

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void* __libc_valloc(std::size_t);
void* __libc_pvalloc(std::size_t);
void __libc_free(void*);
}

namespace skid::test {
namespace {
constexpr int kKinds = static_cast<int>(AllocKind::kCount);
// Constant-initialised: valid before any static constructor allocates.
std::atomic<long> g_counts[kKinds];
std::atomic<long> g_frees{0};

inline void count(AllocKind k) { g_counts[static_cast<int>(k)].fetch_add(1, std::memory_order_relaxed); }
inline void count_free(void* p) {
  if (p) g_frees.fetch_add(1, std::memory_order_relaxed);
}
std::size_t min_align(std::size_t a) { return a < sizeof(void*) ? sizeof(void*) : a; }

void* new_or_throw(std::size_t n) {
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* new_aligned_or_throw(std::size_t n, std::align_val_t a) {
  if (void* p = __libc_memalign(min_align(static_cast<std::size_t>(a)), n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace

const char* to_string(AllocKind k) {
  static const char* const names[kKinds] = {
      "operator new", "operator new[]", "operator new(nothrow)", "operator new[](nothrow)",
      "operator new(align)", "operator new[](align)", "operator new(align, nothrow)",
      "operator new[](align, nothrow)", "malloc", "calloc", "realloc", "aligned_alloc",
      "posix_memalign", "memalign", "valloc", "pvalloc"};
  const int i = static_cast<int>(k);
  return i >= 0 && i < kKinds ? names[i] : "?";
}

long allocations(AllocKind k) { return g_counts[static_cast<int>(k)].load(std::memory_order_relaxed); }
long allocations() {
  long n = 0;
  for (int i = 0; i < kKinds; ++i) n += g_counts[i].load(std::memory_order_relaxed);
  return n;
}
long deallocations() { return g_frees.load(std::memory_order_relaxed); }

}  // namespace skid::test

using skid::test::AllocKind;
using skid::test::count;
using skid::test::count_free;

extern "C" {
void* malloc(std::size_t n) {
  count(AllocKind::kMalloc);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) {
  count(AllocKind::kCalloc);
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) {
  count(AllocKind::kRealloc);
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) {
  count(AllocKind::kAlignedAlloc);
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) {
  count(AllocKind::kPosixMemalign);
  if (a < sizeof(void*) || (a & (a - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(a, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void* memalign(std::size_t a, std::size_t n) {
  count(AllocKind::kMemalign);
  return __libc_memalign(a, n);
}
void* valloc(std::size_t n) {
  count(AllocKind::kValloc);
  return __libc_valloc(n);
}
void* pvalloc(std::size_t n) {
  count(AllocKind::kPvalloc);
  return __libc_pvalloc(n);
}
void free(void* p) {
  count_free(p);
  __libc_free(p);
}
}

void* operator new(std::size_t n) {
  count(AllocKind::kNew);
  return skid::test::new_or_throw(n);
}
void* operator new[](std::size_t n) {
  count(AllocKind::kNewArray);
  return skid::test::new_or_throw(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  count(AllocKind::kNewNothrow);
  return __libc_malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  count(AllocKind::kNewArrayNothrow);
  return __libc_malloc(n ? n : 1);
}
void* operator new(std::size_t n, std::align_val_t a) {
  count(AllocKind::kNewAligned);
  return skid::test::new_aligned_or_throw(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a) {
  count(AllocKind::kNewArrayAligned);
  return skid::test::new_aligned_or_throw(n, a);
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  count(AllocKind::kNewAlignedNothrow);
  return __libc_memalign(skid::test::min_align(static_cast<std::size_t>(a)), n ? n : 1);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  count(AllocKind::kNewArrayAlignedNothrow);
  return __libc_memalign(skid::test::min_align(static_cast<std::size_t>(a)), n ? n : 1);
}

void operator delete(void* p) noexcept { free(p); }
void operator delete[](void* p) noexcept { free(p); }
void operator delete(void* p, std::size_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t) noexcept { free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { free(p); }
void operator delete(void* p, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { free(p); }
