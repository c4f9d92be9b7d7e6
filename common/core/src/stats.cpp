#include "ls/core/stats.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

namespace ls {
namespace {

// The value of 0-based rank k of the finite values (k clamped to the last), or nullopt.
template <class RankOf>
std::optional<double> ranked(std::vector<double>& values, RankOf rankOf) {
  std::erase_if(values, [](double v) { return !std::isfinite(v); });
  if (values.empty()) return std::nullopt;
  const std::size_t k = std::min(rankOf(values.size()), values.size() - 1);
  const auto at = values.begin() + static_cast<std::ptrdiff_t>(k);
  std::nth_element(values.begin(), at, values.end());
  return *at;
}

double fraction(double p) { return std::clamp(std::isnan(p) ? 0.0 : p, 0.0, 100.0) / 100.0; }

}  // namespace

std::optional<double> percentile(std::vector<double> values, double p) {
  const double q = fraction(p);
  return ranked(values, [q](std::size_t n) -> std::size_t {
    const double rank = std::ceil(q * static_cast<double>(n));
    return rank < 1.0 ? 0 : static_cast<std::size_t>(rank) - 1;
  });
}

std::optional<double> upperPercentile(std::vector<double> values, double p) {
  const double q = fraction(p);
  return ranked(values, [q](std::size_t n) {
    return static_cast<std::size_t>(q * static_cast<double>(n));
  });
}

double median(std::vector<double> values) {
  return upperPercentile(std::move(values), 50.0).value_or(0.0);
}

}  // namespace ls
