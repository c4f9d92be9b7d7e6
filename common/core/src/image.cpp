#include "ls/core/image.h"

#include <cmath>

namespace ls {

SanitizeReport sanitize(std::span<float> values) {
  SanitizeReport report;
  for (float& v : values) {
    if (v >= 0.0f && v <= 3.4028235e38f) continue;  // finite, non-negative: the common case
    if (std::isnan(v)) {
      ++report.nan;
    } else if (std::isinf(v)) {
      ++report.infinite;
    } else {
      ++report.negative;
    }
    v = 0.0f;
  }
  return report;
}

}  // namespace ls
