#include "ls/core/check.h"

#include <cstdio>
#include <cstdlib>

namespace ls::detail {

void checkFailed(const char* file, int line, const char* function,
                 const char* condition) noexcept {
  std::fprintf(stderr, "%s:%d: check failed: %s (in %s)\n", file, line, condition, function);
  std::fflush(stderr);
  std::abort();
}

}  // namespace ls::detail
