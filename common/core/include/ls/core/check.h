#pragma once
// Internal invariants: conditions that only a bug in this code base can break (never bad input,
// which stays a Result / Error / Status for the caller to handle).
//
// LS_CHECK(cond)   always on: when cond is false, prints "file:line: check failed: cond" (and
//                  the function) to stderr and aborts.
// LS_DCHECK(cond)  the same where LS_DCHECKS is defined as 1 (ls_core sets it for Debug and
//                  RelWithDebInfo builds, and for the test suite via the LS_DCHECKS option);
//                  otherwise cond is not evaluated (it is still compiled, so it cannot rot).
//
// Both are statements: `LS_CHECK(a.size() == b.size());`.

namespace ls::detail {

/// Prints the failed check and aborts; never returns.
[[noreturn]] void checkFailed(const char* file, int line, const char* function,
                              const char* condition) noexcept;

}  // namespace ls::detail

#define LS_CHECK(cond)                                                      \
  do {                                                                      \
    if (!(cond)) [[unlikely]]                                               \
      ::ls::detail::checkFailed(__FILE__, __LINE__, __func__, #cond);       \
  } while (false)

#if defined(LS_DCHECKS) && LS_DCHECKS
#define LS_DCHECK_IS_ON 1
#define LS_DCHECK(cond) LS_CHECK(cond)
#else
#define LS_DCHECK_IS_ON 0
#define LS_DCHECK(cond)                                                     \
  do {                                                                      \
    if (false) static_cast<void>(cond);                                     \
  } while (false)
#endif
