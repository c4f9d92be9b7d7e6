#pragma once
// Counts the heap allocations of a test binary, for the no-allocation-per-frame tests: replaces
// the global operator new/delete. Include it from exactly one source file of a test executable
// (each tests/<layer>/x_test.cpp is its own executable), never from a library.
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace ls::test {
/// Number of operator new calls so far.
inline std::atomic<std::size_t> allocationCount{0};
}  // namespace ls::test

// GCC 12 flags the malloc/free pair of a replaced operator new/delete as mismatched once
// inlined.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

void* operator new(std::size_t n) {
  ++ls::test::allocationCount;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
