#pragma once
// The suites' wall clock (private to ls_bench_suite).
#include <chrono>

namespace ls::bench {

/// Seconds since an arbitrary epoch, monotonic.
inline double nowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace ls::bench
