// One allocation counter for every no-allocation test. Linking tests/support/alloc_counter.cpp
// into a test binary replaces operator new / delete (plain, array, nothrow, aligned, sized) and the
// C allocation functions (malloc, calloc, realloc, aligned_alloc, posix_memalign, memalign, valloc,
// pvalloc, free) with versions that count each call and forward to glibc's __libc_* entry points.
// Counting is always on; a test reads the difference over the code under test.
#pragma once
#include <cstddef>

namespace skid::test {

enum class AllocKind : int {
  kNew, kNewArray, kNewNothrow, kNewArrayNothrow, kNewAligned, kNewArrayAligned,
  kNewAlignedNothrow, kNewArrayAlignedNothrow,
  kMalloc, kCalloc, kRealloc, kAlignedAlloc, kPosixMemalign, kMemalign, kValloc, kPvalloc,
  kCount
};
const char* to_string(AllocKind k);

// Allocations of one kind / of every kind since the process started (all threads).
long allocations(AllocKind k);
long allocations();
long deallocations();  // operator delete in all forms and free (null pointers not counted)

// Counts the allocations made between construction and each call of count().
class AllocationScope {
 public:
  AllocationScope() : start_(allocations()) {}
  long count() const { return allocations() - start_; }

 private:
  long start_;
};

}  // namespace skid::test
