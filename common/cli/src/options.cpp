#include "ls/cli/options.h"

#include <charconv>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

namespace ls::cli {
namespace {

std::string fmtBound(double v) {
  if (std::abs(v) >= 1e15) return v < 0 ? "-inf" : "inf";
  if (v == std::floor(v)) return fmt::format("{}", static_cast<long long>(v));
  return fmt::format("{:g}", v);
}

}  // namespace

CLI::Validator inRange(double lo, double hi) {
  const std::string range = "[" + fmtBound(lo) + ", " + fmtBound(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        double v = 0.0;
        const char* b = s.data();
        const char* e = b + s.size();
        const auto r = std::from_chars(b, e, v);
        if (s.empty() || r.ec != std::errc() || r.ptr != e || !std::isfinite(v))
          return "'" + s + "' is not a number (expected one in " + range + ")";
        if (v < lo || v > hi) return "'" + s + "' is out of range " + range;
        return {};
      },
      "NUMBER in " + range, "range");
}

CLI::Validator integerIn(std::int64_t lo, std::int64_t hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        std::int64_t v = 0;
        const char* b = s.data();
        const char* e = b + s.size();
        const auto r = std::from_chars(b, e, v);
        if (s.empty() || r.ec == std::errc::result_out_of_range)
          return "'" + s + "' is out of range " + range;
        if (r.ec != std::errc() || r.ptr != e)
          return "'" + s + "' is not an integer (expected one in " + range + ")";
        if (v < lo || v > hi) return "'" + s + "' is out of range " + range;
        return {};
      },
      "INT in " + range, "integer range");
}

}  // namespace ls::cli
