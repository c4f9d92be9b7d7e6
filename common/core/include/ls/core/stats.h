#pragma once
// Order statistics of a sample, one definition for the whole project (issue 23): the client's
// stats summary, the stream server's stage timings, the budget controller's windows and the
// bench's medians all call these.
//
// Both rules pick a value of the sample (no interpolation) from its finite values (NaN and
// +-Inf are left out; none left: nullopt), with p clamped to [0, 100] and n the finite count:
//   percentile(v, p)      nearest rank: the smallest value with at least p % of the values at
//                         or below it, rank max(1, ceil(p/100 n)) of the sorted values (1-based).
//   upperPercentile(v, p) the smallest value with more than p % of the values at or below it,
//                         rank min(n, floor(p/100 n) + 1). For p = 50 the upper median: the
//                         middle value for odd n, the upper of the two middle ones for even n.
// The two agree unless p/100 n is a whole number (then upperPercentile is one rank higher).
#include <optional>
#include <vector>

namespace ls {

/// Nearest-rank percentile (see above); nullopt when no value is finite.
std::optional<double> percentile(std::vector<double> values, double p);
/// The upper rule (see above); nullopt when no value is finite.
std::optional<double> upperPercentile(std::vector<double> values, double p);
/// The upper median, upperPercentile(values, 50); 0 when no value is finite.
double median(std::vector<double> values);

}  // namespace ls
