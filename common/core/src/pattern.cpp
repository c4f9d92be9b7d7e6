#include "ls/core/pattern.h"

#include "ls/core/ladder.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <type_traits>

#include <glm/common.hpp>

namespace ls {
namespace {

__extension__ typedef unsigned __int128 U128;

constexpr std::uint64_t kTwo53 = std::uint64_t{1} << 53;
// The largest double below 1 (1 - 2^-53): where the exact value would round up to 1.
constexpr double kOneMinusEpsilon = 0x1.fffffffffffffp-1;

std::uint64_t reverseBits64(std::uint64_t x) {
  // Swap ever larger halves: bits, pairs, nibbles, then bytes.
  x = ((x >> 1) & 0x5555555555555555ull) | ((x & 0x5555555555555555ull) << 1);
  x = ((x >> 2) & 0x3333333333333333ull) | ((x & 0x3333333333333333ull) << 2);
  x = ((x >> 4) & 0x0f0f0f0f0f0f0f0full) | ((x & 0x0f0f0f0f0f0f0f0full) << 4);
  return __builtin_bswap64(x);
}

int bitWidth128(U128 x) {
  const auto hi = static_cast<std::uint64_t>(x >> 64);
  return static_cast<int>(hi != 0 ? 64 + std::bit_width(hi)
                                   : std::bit_width(static_cast<std::uint64_t>(x)));
}

// Correctly rounded n / d for 0 < n < d < 2^126, by long division: scale n by 2^e so that the
// quotient lies in [1,2), take 53 quotient bits, round half to even on the remainder.
double divideCorrectlyRounded(U128 n, U128 d) {
  int e = bitWidth128(d) - bitWidth128(n);
  U128 r = n << e;
  if (r < d) {
    r <<= 1;
    ++e;
  }
  // Now d <= r < 2d: n/d = (r/d) 2^-e with r/d in [1,2).
  std::uint64_t q = 0;
  for (int bit = 0; bit < 53; ++bit) {
    q <<= 1;
    if (r >= d) {
      q |= 1;
      r -= d;
    }
    r <<= 1;  // r < 2d < 2^127
  }
  // r is twice the remainder: above d rounds up, equal to d is a tie.
  if (r > d || (r == d && (q & 1) != 0)) ++q;  // q may become 2^53, still exact
  return std::ldexp(static_cast<double>(q), -e - 52);
}

// Radical inverse by digits: the digits of index reversed form the integer n = sum d_j b^(k-1-j)
// over d = b^k. While d <= 2^53 both are exact doubles and one IEEE division rounds n/d
// correctly (indices < 3^33 ~ 5.6e15 in base 3); larger d finish in 128-bit integers, where
// b^k <= b * index < 2^96. Base is unsigned, or std::integral_constant for a compile-time base
// (the digit divisions then become multiplications).
template <typename Base>
double radicalInverseDigits(Base base, std::uint64_t index) {
  std::uint64_t n = 0;
  std::uint64_t d = 1;
  while (index > 0 && d <= kTwo53 / base) {
    n = n * base + index % base;
    index /= base;
    d *= base;
  }
  if (index == 0) return static_cast<double>(n) / static_cast<double>(d);
  U128 n128 = n;
  U128 d128 = d;
  while (index > 0) {
    n128 = n128 * base + index % base;
    index /= base;
    d128 *= base;
  }
  if (n128 == 0) return 0.0;
  return std::min(divideCorrectlyRounded(n128, d128), kOneMinusEpsilon);
}

using Base3 = std::integral_constant<unsigned, 3>;
using Base5 = std::integral_constant<unsigned, 5>;

// Base 2: the radical inverse is the reversed 64-bit index over 2^64. The conversion rounds
// correctly (and is exact for index < 2^53, whose reversal has at most 53 significant bits);
// the scaling by 2^-64 is exact.
double radicalInverse2(std::uint64_t index) {
  return std::min(static_cast<double>(reverseBits64(index)) * 0x1p-64, kOneMinusEpsilon);
}

// ---- Owen-scrambled Sobol --------------------------------------------------------------------

// 64-bit avalanche mixer (the splitmix64 finalizer).
std::uint64_t mix64(std::uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebull;
  x ^= x >> 31;
  return x;
}

constexpr std::uint64_t kGolden = 0x9e3779b97f4a7c15ull;

// Word v of the random stream keyed by key: splitmix64's output number v + 1 from state key.
std::uint64_t hashWord(std::uint64_t key, std::uint64_t v) {
  return mix64(key + (v + 1) * kGolden);
}

// Per-dimension scramble key derived from the seed.
std::uint64_t scrambleKey(std::uint32_t seed, std::uint64_t dim) {
  return mix64(mix64(seed) + (dim + 1) * kGolden);
}

// Owen's nested uniform scramble of a binary fraction c (digit 1 in bit 63): digit L is flipped
// by a random bit that depends on digits 1..L-1 of c only, one independent bit per node of the
// binary tree of prefixes. The flips of six levels come from one hashed word: for levels
// 6g .. 6g+5 below the prefix p = the first 6g digits, word = hash(key, (p, g)), and the flip at
// level 6g+j under the j further digits t is bit 2^j - 1 + t of it (63 tree nodes in 64 bits).
// Six groups scramble the first 36 digits exactly (given an ideal hash); digits 37..64 are XORed
// with a random word of the 36-digit prefix, which for all points of index < 2^36 (whose later
// input digits are zero) is again exactly Owen's scramble.
std::uint64_t owenScramble(std::uint64_t c, std::uint64_t key) {
  constexpr int kGroupLevels = 6;
  constexpr int kGroups = 6;
  std::uint64_t out = c;
  for (int g = 0; g < kGroups; ++g) {
    const int level0 = g * kGroupLevels;  // digits above this group
    const std::uint64_t prefix = level0 == 0 ? 0 : c >> (64 - level0);
    const std::uint64_t word = hashWord(key, (prefix << 3) | static_cast<std::uint64_t>(g));
    // node = 2^j - 1 + t, built digit by digit: node' = 2 node + 1 + digit.
    std::uint64_t node = 0;
    for (int level = level0; level < level0 + kGroupLevels; ++level) {
      out ^= ((word >> node) & 1) << (63 - level);  // digit index level is bit 63 - level
      node = 2 * node + 1 + ((c >> (63 - level)) & 1);
    }
  }
  constexpr int kExact = kGroups * kGroupLevels;  // 36
  const std::uint64_t tail = hashWord(key, ((c >> (64 - kExact)) << 3) | kGroups);
  return out ^ (tail >> kExact);
}

// Sobol's second dimension: generator matrix = Pascal's triangle mod 2; direction vector j
// (MSB first) is row j of it, v_{j+1} = v_j ^ (v_j >> 1).
std::uint64_t sobolDim1(std::uint64_t index) {
  std::uint64_t v = std::uint64_t{1} << 63;
  std::uint64_t r = 0;
  for (; index != 0; index >>= 1, v ^= v >> 1)
    if ((index & 1) != 0) r ^= v;
  return r;
}

// The top 53 bits of a 64-bit fraction, as a double in [0,1).
double toUnit(std::uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1p-53; }

// ---- Relaxed Halton --------------------------------------------------------------------------

// Block boundaries 8 * 3^k: block k is [kRelaxedBlocks[k-1], kRelaxedBlocks[k]).
constexpr std::array<std::size_t, 6> kRelaxedBlocks = {ladderCount(0), ladderCount(1), ladderCount(2),
                                                       ladderCount(3), ladderCount(4), ladderCount(5)};

// Relaxation settings, chosen by measuring the minimum distance and the build time (see
// tests/core/pattern_test.cpp and bench/pattern_bench.cpp):
//  - 32 density samples per point: 16 lose 5-17 % of the minimum distance at 72..1944; 64, at
//    twice the cost, are no better (-10 % .. +8 %: the local minimum Lloyd lands in shifts);
//  - 20 Lloyd iterations per block: the discrete iteration is at its fixed point by then for
//    all blocks (10 lose up to 11 %, at 72; 30 give identical minimum distances);
//  - Voronoi cells are computed over the square grown by 0.1 point spacings (1/sqrt(n)) on each
//    side, centroids clamped back into [0,1)^2. In the plain square a block's boundary points
//    settle half a spacing from the walls, which for the next, sqrt(3)-times denser block puts
//    them 0.87 new spacings away: new points get squeezed into slivers between them and the
//    wall, and those pairs set the minimum distance (0.47-0.59 / sqrt(n) measured). The small
//    margin moves the boundary rows of all blocks closer to the walls and removes most of these
//    slivers (0.63-0.72 / sqrt(n) measured); 0.05 and 0.15 were slightly worse.
// The table then takes about 90 ms of CPU time to build (Release, one core, median of
// BM_RelaxedTableBuild), well under the 0.5 s budget.
constexpr double kSamplesPerPoint = 32.0;
constexpr int kLloydIterations = 20;
constexpr double kMarginSpacings = 0.1;

// Uniform grid over the unit square for nearest-point queries (points sorted by cell).
class PointGrid {
 public:
  explicit PointGrid(std::span<const glm::dvec2> pts)
      : pts_(pts),
        side_(std::max<std::size_t>(1, static_cast<std::size_t>(
                                           std::sqrt(static_cast<double>(pts.size()))))),
        start_(side_ * side_ + 1, 0),
        order_(pts.size()) {
    // Counting sort of the point indices by cell.
    for (const glm::dvec2& p : pts_) ++start_[cellOf(p) + 1];
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < pts_.size(); ++i) order_[fill[cellOf(pts_[i])]++] = i;
  }

  /// Index of the point nearest to q (lowest index among exact ties): rings of cells around q's
  /// cell are searched until no unsearched cell can hold a nearer point.
  std::size_t nearest(const glm::dvec2& q) const {
    const double h = 1.0 / static_cast<double>(side_);
    const auto cx = static_cast<std::ptrdiff_t>(cellCoord(q.x));
    const auto cy = static_cast<std::ptrdiff_t>(cellCoord(q.y));
    const auto side = static_cast<std::ptrdiff_t>(side_);
    double best = std::numeric_limits<double>::infinity();
    std::size_t bestIndex = 0;
    for (std::ptrdiff_t r = 0;; ++r) {
      for (std::ptrdiff_t y = cy - r; y <= cy + r; ++y) {
        if (y < 0 || y >= side) continue;
        const bool edgeRow = (y == cy - r || y == cy + r);
        for (std::ptrdiff_t x = cx - r; x <= cx + r; x += (edgeRow || r == 0) ? 1 : 2 * r) {
          if (x < 0 || x >= side) continue;
          const auto c = static_cast<std::size_t>(y * side + x);
          for (std::size_t k = start_[c]; k < start_[c + 1]; ++k) {
            const std::size_t i = order_[k];
            const glm::dvec2 d = pts_[i] - q;
            const double d2 = d.x * d.x + d.y * d.y;
            if (d2 < best || (d2 == best && i < bestIndex)) {
              best = d2;
              bestIndex = i;
            }
          }
        }
      }
      // Every point outside the searched (2r+1)^2 block lies beyond one of its sides that is
      // inside the grid; with no such side left, the search is complete.
      constexpr double kNone = std::numeric_limits<double>::infinity();
      const auto lo = [&](std::ptrdiff_t c, double v) {
        return c - r > 0 ? v - static_cast<double>(c - r) * h : kNone;
      };
      const auto hi = [&](std::ptrdiff_t c, double v) {
        return c + r + 1 < side ? static_cast<double>(c + r + 1) * h - v : kNone;
      };
      const double gap = std::min({lo(cx, q.x), hi(cx, q.x), lo(cy, q.y), hi(cy, q.y)});
      if (gap == kNone || best <= gap * gap) return bestIndex;
    }
  }

 private:
  std::size_t cellCoord(double v) const {
    const auto c = static_cast<std::size_t>(std::max(0.0, v * static_cast<double>(side_)));
    return std::min(c, side_ - 1);
  }
  std::size_t cellOf(const glm::dvec2& p) const {
    return cellCoord(p.y) * side_ + cellCoord(p.x);
  }

  std::span<const glm::dvec2> pts_;
  std::size_t side_;
  std::vector<std::size_t> start_;
  std::vector<std::size_t> order_;
};

// Lloyd's method on pts[fixed, pts.size()) with pts[0, fixed) held: each iteration assigns the
// density samples (centres of a g x g grid over the square grown by the margin) to their nearest
// point and moves every free point to the centroid of its samples, c_i = sum_{s in V_i} s / |V_i|,
// clamped into [0,1)^2. Bounded, not toroidal: cells end at the (grown) square's sides.
void relaxBlock(std::span<glm::dvec2> pts, std::size_t fixed, int iterations) {
  const std::size_t n = pts.size();
  const double margin = kMarginSpacings / std::sqrt(static_cast<double>(n));
  const auto g = static_cast<std::size_t>(
      std::ceil(std::sqrt(kSamplesPerPoint * static_cast<double>(n)) * (1.0 + 2.0 * margin)));
  const double h = (1.0 + 2.0 * margin) / static_cast<double>(g);
  std::vector<glm::dvec2> sum(n - fixed);
  std::vector<std::size_t> count(n - fixed);
  for (int iter = 0; iter < iterations; ++iter) {
    const PointGrid grid(pts);
    std::fill(sum.begin(), sum.end(), glm::dvec2(0.0));
    std::fill(count.begin(), count.end(), 0);
    for (std::size_t sy = 0; sy < g; ++sy) {
      for (std::size_t sx = 0; sx < g; ++sx) {
        const glm::dvec2 s{(static_cast<double>(sx) + 0.5) * h - margin,
                           (static_cast<double>(sy) + 0.5) * h - margin};
        const std::size_t i = grid.nearest(s);
        if (i < fixed) continue;
        sum[i - fixed] += s;
        ++count[i - fixed];
      }
    }
    for (std::size_t i = fixed; i < n; ++i) {
      if (count[i - fixed] == 0) continue;
      const glm::dvec2 c = sum[i - fixed] / static_cast<double>(count[i - fixed]);
      pts[i] = glm::clamp(c, glm::dvec2(0.0), glm::dvec2(kOneMinusEpsilon));
    }
  }
}

const std::vector<glm::dvec2>& relaxedTable() {
  static const std::vector<glm::dvec2> table = computeRelaxedHalton();  // thread-safe init
  return table;
}

}  // namespace

NameTable<Pattern> patternNames() {
  static constexpr NamedValue<Pattern> kNames[] = {{"halton", Pattern::Halton},
                                                   {"halton-relaxed", Pattern::HaltonRelaxed},
                                                   {"sobol", Pattern::Sobol}};
  return kNames;
}

std::string_view patternName(Pattern p) { return nameOf(patternNames(), p); }

std::optional<Pattern> parsePattern(std::string_view name) { return valueNamed(patternNames(), name); }

double radicalInverse(unsigned base, std::uint64_t index) {
  switch (base) {
    case 0:
    case 1: return 0.0;
    case 2: return radicalInverse2(index);
    case 3: return radicalInverseDigits(Base3{}, index);
    case 5: return radicalInverseDigits(Base5{}, index);
    default: return radicalInverseDigits(base, index);
  }
}

glm::dvec2 halton(std::uint64_t index) {
  return {radicalInverse2(index), radicalInverseDigits(Base3{}, index)};
}

glm::dvec2 sobolOwen(std::uint64_t index, std::uint32_t seed) {
  // Dimension 0 is the van der Corput sequence: the index's bits reversed.
  const std::uint64_t x = owenScramble(reverseBits64(index), scrambleKey(seed, 0));
  const std::uint64_t y = owenScramble(sobolDim1(index), scrambleKey(seed, 1));
  return {toUnit(x), toUnit(y)};
}

std::size_t relaxedPatternLimit() { return kRelaxedBlocks.back(); }

std::vector<glm::dvec2> computeRelaxedHalton() {
  std::vector<glm::dvec2> pts(relaxedPatternLimit());
  for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = halton(i);
  std::size_t begin = 0;
  for (std::size_t end : kRelaxedBlocks) {
    relaxBlock(std::span<glm::dvec2>(pts.data(), end), begin, kLloydIterations);
    begin = end;
  }
  return pts;
}

std::vector<glm::dvec2> generatePattern(Pattern p, std::size_t n) {
  std::vector<glm::dvec2> out(n);
  switch (p) {
    case Pattern::Halton:
      for (std::size_t i = 0; i < n; ++i) out[i] = halton(i);
      break;
    case Pattern::HaltonRelaxed: {
      const std::vector<glm::dvec2>& table = relaxedTable();
      const std::size_t m = std::min(n, table.size());
      std::copy(table.begin(), table.begin() + static_cast<std::ptrdiff_t>(m), out.begin());
      for (std::size_t i = m; i < n; ++i) out[i] = halton(i);
      break;
    }
    case Pattern::Sobol:
      for (std::size_t i = 0; i < n; ++i) out[i] = sobolOwen(i);
      break;
  }
  return out;
}

}  // namespace ls
