// Exactness, stratification and blue-noise quality of the sample patterns
// (common/core/src/pattern.cpp).
#include "ls/core/pattern.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <thread>

#include <gtest/gtest.h>

namespace ls {
namespace {

__extension__ typedef unsigned __int128 U128;

constexpr double kOneMinusEpsilon = 0x1.fffffffffffffp-1;

// Reference radical inverse as the exact rational n/d: the base-b digits of index reversed over
// b^k (k = number of digits).
struct Rational {
  U128 n = 0;
  U128 d = 1;
};

Rational exactRadicalInverse(unsigned base, std::uint64_t index) {
  Rational r;
  for (; index > 0; index /= base) {
    r.n = r.n * base + index % base;
    r.d *= base;
  }
  return r;
}

int bitWidth128(U128 x) {
  int w = 0;
  for (; x != 0; x >>= 1) ++w;
  return w;
}

// Whether v is n/d correctly rounded to double (ties to even), given d < 2^72, with the one
// documented exception: values that round to 1 are returned as the largest double below 1.
// v = q 2^-s with integer q < 2^53 is correctly rounded iff |n/d - q 2^-s| <= 2^-(s+1), that
// is |n 2^(s+1) - 2 q d| <= d (which fits 128 bits: both sides are about q d < 2^125).
bool isCorrectlyRounded(double v, const Rational& r) {
  if (r.n == 0) return v == 0.0;
  if (!(v > 0.0 && v < 1.0)) return false;
  // Rounds up to 1 iff 1 - n/d <= 2^-54 (1 is even, so a tie goes there too).
  if (((r.d - r.n) << 54) <= r.d) return v == kOneMinusEpsilon;
  int ex = 0;
  const double m = std::frexp(v, &ex);  // v = m 2^ex, m in [0.5, 1)
  const auto q = static_cast<std::uint64_t>(std::ldexp(m, 53));
  const int s = 53 - ex;
  const U128 lhs = r.n << (s + 1);
  const U128 rhs = U128{2} * q * r.d;
  const U128 diff = lhs > rhs ? lhs - rhs : rhs - lhs;
  if (diff < r.d) return true;
  return diff == r.d && (q & 1) == 0;  // a tie must land on the even neighbour
}

std::vector<std::uint64_t> testIndices() {
  std::vector<std::uint64_t> idx;
  for (std::uint64_t i = 0; i < 5000; ++i) idx.push_back(i);
  const std::uint64_t two32 = std::uint64_t{1} << 32;
  for (std::uint64_t k = 0; k < 2000; ++k) {
    idx.push_back(two32 - 1 - k);
    idx.push_back(two32 + k);
  }
  // Powers and neighbours of the bases, where digit strings are all zeros or all (b-1).
  for (std::uint64_t b : {2ull, 3ull, 5ull, 7ull, 10ull}) {
    for (U128 p = b; p <= std::numeric_limits<std::uint64_t>::max(); p *= b) {
      const auto v = static_cast<std::uint64_t>(p);
      idx.insert(idx.end(), {v - 1, v, v + 1});
    }
  }
  idx.push_back(std::numeric_limits<std::uint64_t>::max());
  idx.push_back(std::numeric_limits<std::uint64_t>::max() - 1);
  std::mt19937_64 rng(11);
  for (int k = 0; k < 20000; ++k) {
    idx.push_back(rng());
    idx.push_back(rng() >> (rng() % 64));  // all magnitudes
  }
  return idx;
}

TEST(RadicalInverse, CorrectlyRoundedAgainstExactRational) {
  const std::vector<std::uint64_t> idx = testIndices();
  for (unsigned base : {2u, 3u, 5u, 6u, 7u, 10u, 13u, 255u}) {
    int checked = 0;
    for (std::uint64_t i : idx) {
      const Rational r = exactRadicalInverse(base, i);
      const double v = radicalInverse(base, i);
      ASSERT_GE(v, 0.0);
      ASSERT_LT(v, 1.0);
      if (bitWidth128(r.d) >= 72) continue;  // beyond the reference's 128-bit range
      ASSERT_TRUE(isCorrectlyRounded(v, r)) << "base " << base << " index " << i << " v " << v;
      ++checked;
    }
    EXPECT_GT(checked, static_cast<int>(idx.size() * 9 / 10)) << base;
  }
}

// Large bases, where b^k reaches 2^96: against long double (64-bit mantissa), within an ulp.
TEST(RadicalInverse, LargeBasesAgreeWithLongDouble) {
  const std::vector<std::uint64_t> idx = testIndices();
  for (unsigned base : {1009u, 65537u, 1000003u, 4294967291u}) {
    for (std::uint64_t i : idx) {
      long double ref = 0.0L;
      long double scale = 1.0L / static_cast<long double>(base);
      for (std::uint64_t j = i; j > 0; j /= base, scale /= static_cast<long double>(base))
        ref += static_cast<long double>(j % base) * scale;
      const double v = radicalInverse(base, i);
      ASSERT_LT(v, 1.0);
      const double ulp = std::nextafter(v, 2.0) - v;
      ASSERT_LE(std::abs(static_cast<long double>(v) - ref), static_cast<long double>(ulp))
          << base << " " << i;
    }
  }
}

std::uint32_t reverse32Slow(std::uint32_t x) {
  std::uint32_t r = 0;
  for (int b = 0; b < 32; ++b) r |= ((x >> b) & 1u) << (31 - b);
  return r;
}

TEST(RadicalInverse, Base2IsExactBitReversal) {
  std::mt19937 rng(5);
  for (int k = 0; k < 200000; ++k) {
    const std::uint32_t i = k < 1000 ? static_cast<std::uint32_t>(k)
                                     : static_cast<std::uint32_t>(rng());
    ASSERT_EQ(radicalInverse(2, i), std::ldexp(static_cast<double>(reverse32Slow(i)), -32)) << i;
  }
  ASSERT_EQ(radicalInverse(2, 0xffffffffull), 1.0 - 0x1p-32);
  // radicalInverse(b, b^k) = b^-(k+1); the division 1/b^(k+1) is exact IEEE rounding.
  for (int k = 0; k < 64; ++k)
    EXPECT_EQ(radicalInverse(2, std::uint64_t{1} << k), std::ldexp(1.0, -(k + 1))) << k;
  std::uint64_t p = 1;
  for (int k = 0; k < 33; ++k, p *= 3)
    EXPECT_EQ(radicalInverse(3, p), 1.0 / (3.0 * static_cast<double>(p))) << k;
  // Values that would round to 1 stay below it.
  EXPECT_EQ(radicalInverse(2, std::numeric_limits<std::uint64_t>::max()), kOneMinusEpsilon);
  EXPECT_EQ(radicalInverse(3, 12157665459056928800ull), kOneMinusEpsilon);  // 3^40 - 1
  EXPECT_EQ(radicalInverse(1, 12345), 0.0);
}

TEST(Halton, IsRadicalInversesInBases2And3) {
  for (std::uint64_t i : testIndices()) {
    const glm::dvec2 p = halton(i);
    ASSERT_EQ(p.x, radicalInverse(2, i));
    ASSERT_EQ(p.y, radicalInverse(3, i));
  }
}

// The box index of an exact radical-inverse value: a point of the first N < 3^8 Halton points
// lies either on a box edge j/3^b (and its double then differs from it by < 1e-15) or at least
// 3^-8 * 3^b away from every edge; + 1e-9 therefore classifies the exact value.
std::size_t boxIndex(double v, double boxes) {
  return static_cast<std::size_t>(std::floor(v * boxes + 1e-9));
}

TEST(Halton, PrefixesAreStratifiedInElementaryBoxes) {
  for (auto [a, b] : {std::pair{3, 0}, {3, 1}, {3, 2}, {3, 3}, {3, 4}, {1, 1}, {2, 2}, {4, 2},
                      {5, 3}, {6, 4}, {0, 5}, {9, 0}}) {
    const std::size_t nx = std::size_t{1} << a;
    std::size_t ny = 1;
    for (int k = 0; k < b; ++k) ny *= 3;
    const std::vector<glm::dvec2> pts = generatePattern(Pattern::Halton, nx * ny);
    std::vector<int> count(nx * ny, 0);
    for (const glm::dvec2& p : pts) {
      ASSERT_GE(p.x, 0.0);
      ASSERT_LT(p.x, 1.0);
      ASSERT_GE(p.y, 0.0);
      ASSERT_LT(p.y, 1.0);
      const std::size_t ix = boxIndex(p.x, static_cast<double>(nx));
      const std::size_t iy = boxIndex(p.y, static_cast<double>(ny));
      ASSERT_LT(ix, nx);
      ASSERT_LT(iy, ny);
      ++count[iy * nx + ix];
    }
    for (int c : count) ASSERT_EQ(c, 1) << "N = 2^" << a << " 3^" << b;
  }
}

// (0,m,2)-net: every elementary box of area 2^-m (2^j x 2^(m-j)) holds exactly one point.
// Coordinates are dyadic (53-bit), so floor(v 2^j) is exact.
void expectNet(const std::vector<glm::dvec2>& pts, int m) {
  const std::size_t n = std::size_t{1} << m;
  ASSERT_EQ(pts.size(), n);
  std::vector<int> count(n);
  for (int j = 0; j <= m; ++j) {
    std::fill(count.begin(), count.end(), 0);
    const double nx = std::ldexp(1.0, j);
    const double ny = std::ldexp(1.0, m - j);
    for (const glm::dvec2& p : pts) {
      const auto ix = static_cast<std::size_t>(p.x * nx);
      const auto iy = static_cast<std::size_t>(p.y * ny);
      ++count[iy * (std::size_t{1} << j) + ix];
    }
    for (int c : count) ASSERT_EQ(c, 1) << "m " << m << " shape 2^" << j << " x 2^" << m - j;
  }
}

TEST(SobolOwen, EveryAlignedBlockIsANet) {
  for (std::uint32_t seed : {0x6c737472u, 12345u, 0u}) {
    for (int m = 0; m <= 12; ++m) {
      for (std::uint64_t block : {0ull, 1ull, 5ull, 1000003ull}) {
        const std::uint64_t n = std::uint64_t{1} << m;
        std::vector<glm::dvec2> pts(n);
        for (std::uint64_t i = 0; i < n; ++i) {
          pts[i] = sobolOwen(block * n + i, seed);
          ASSERT_GE(pts[i].x, 0.0);
          ASSERT_LT(pts[i].x, 1.0);
          ASSERT_GE(pts[i].y, 0.0);
          ASSERT_LT(pts[i].y, 1.0);
        }
        expectNet(pts, m);
      }
    }
  }
  // And the pattern is the default seed.
  const std::vector<glm::dvec2> pts = generatePattern(Pattern::Sobol, 4096);
  for (std::uint64_t i = 0; i < pts.size(); ++i) ASSERT_EQ(pts[i], sobolOwen(i));
  expectNet(pts, 12);
}

TEST(SobolOwen, SeedsGiveDifferentPoints) {
  for (std::uint64_t i = 0; i < 1024; ++i) {
    const glm::dvec2 a = sobolOwen(i, 1);
    const glm::dvec2 b = sobolOwen(i, 2);
    EXPECT_NE(a.x, b.x) << i;
    EXPECT_NE(a.y, b.y) << i;
  }
}

// Owen scrambling randomizes every point uniformly over the square: point 0 over 4096 seeds,
// binned 8x8 (64 expected per bin), passes a chi-square test (63 d.o.f., p = 1e-4 at 118).
TEST(SobolOwen, FirstPointIsUniformOverSeeds) {
  for (std::uint64_t index : {0ull, 1ull, 77ull}) {
    std::vector<int> bins(64, 0);
    for (std::uint32_t seed = 0; seed < 4096; ++seed) {
      const glm::dvec2 p = sobolOwen(index, seed);
      ++bins[static_cast<std::size_t>(p.y * 8) * 8 + static_cast<std::size_t>(p.x * 8)];
    }
    double chi2 = 0.0;
    for (int b : bins) chi2 += (b - 64.0) * (b - 64.0) / 64.0;
    EXPECT_LT(chi2, 118.0) << index;
  }
}

// Owen's nested uniform scramble flips digit L by an independent random bit per prefix of
// digits 1..L-1: on three consecutive levels that is 1 + 2 + 4 = 7 bits, 128 equally likely
// permutations of the 8 three-digit strings. For 128 * 200 seeds, the permutation taken by the
// 8 points whose three digits there run through all strings must show all 128 patterns with
// chi-square below 190 (127 d.o.f., p ~ 1e-4). Checked at the top levels in both dimensions,
// across the scramble's 6-level hash groups (levels 5..7) and deep (33..35), in dimension 0,
// where digit L of point i is bit L of i.
void expectUniformFlipTrees(int dim, int level, std::uint64_t prefix) {
  constexpr int kSeeds = 128 * 200;
  std::map<std::uint32_t, int> counts;
  for (std::uint32_t s = 0; s < kSeeds; ++s) {
    const std::uint32_t seed = s * 2654435761u + 17u;
    std::uint32_t key = 0;
    for (std::uint64_t t = 0; t < 8; ++t) {
      // Dimension 1 needs the first 8 points, whose 3-digit strings are all different too.
      const std::uint64_t index = dim == 0 ? prefix | (t << level) : t;
      const glm::dvec2 p = sobolOwen(index, seed);
      const double v = dim == 0 ? p.x : p.y;
      const auto digits = static_cast<std::uint32_t>(
          static_cast<std::uint64_t>(std::ldexp(v, level + 3)) & 7u);
      key = key * 8 + digits;
    }
    ++counts[key];
  }
  const double expected = kSeeds / 128.0;
  int patterns = 0;
  double chi2 = 0.0;
  for (const auto& [pattern, c] : counts) {
    ++patterns;
    chi2 += (c - expected) * (c - expected) / expected;
  }
  chi2 += (128 - patterns) * expected;
  EXPECT_EQ(patterns, 128) << "dim " << dim << " level " << level;
  EXPECT_LT(chi2, 190.0) << "dim " << dim << " level " << level;
}

TEST(SobolOwen, DigitFlipsAreNestedUniform) {
  expectUniformFlipTrees(0, 0, 0);
  expectUniformFlipTrees(1, 0, 0);
  expectUniformFlipTrees(0, 5, 0b10110);
  expectUniformFlipTrees(0, 33, 0x1234567ull);
}

// Scrambled nets are unbiased with variance ~N^-3 for smooth integrands: over 256 seeds the
// mean estimate of int exp(x+y) is within 5 standard errors of (e-1)^2 and the RMS error at
// N = 1024 is far (100x) below plain Monte Carlo's sigma/sqrt(N).
TEST(SobolOwen, UnbiasedWithLowVarianceOverSeeds) {
  const double exact = (std::exp(1.0) - 1.0) * (std::exp(1.0) - 1.0);
  const double sigmaMc = std::sqrt((std::exp(2.0) - 1.0) * (std::exp(2.0) - 1.0) / 4.0 -
                                   exact * exact);
  const int seeds = 256;
  const std::size_t n = 1024;
  double sum = 0.0;
  double sum2 = 0.0;
  for (int s = 0; s < seeds; ++s) {
    double est = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const glm::dvec2 p = sobolOwen(i, static_cast<std::uint32_t>(s) * 7919u + 1u);
      est += std::exp(p.x + p.y);
    }
    est /= static_cast<double>(n);
    sum += est - exact;
    sum2 += (est - exact) * (est - exact);
  }
  const double rms = std::sqrt(sum2 / seeds);
  const double mean = sum / seeds;
  std::printf("Sobol-Owen N=%zu: RMS error %.3g (Monte Carlo %.3g), mean error %.3g\n", n, rms,
              sigmaMc / std::sqrt(static_cast<double>(n)), mean);
  EXPECT_LT(rms, 0.01 * sigmaMc / std::sqrt(static_cast<double>(n)));
  EXPECT_LT(std::abs(mean), 5.0 * rms / std::sqrt(static_cast<double>(seeds)) + 1e-15);
}

TEST(Patterns, NamesRoundTrip) {
  for (Pattern p : {Pattern::Halton, Pattern::HaltonRelaxed, Pattern::Sobol})
    EXPECT_EQ(parsePattern(patternName(p)), p);
  EXPECT_EQ(patternName(Pattern::HaltonRelaxed), "halton-relaxed");
  EXPECT_EQ(parsePattern("halton"), Pattern::Halton);
  EXPECT_EQ(parsePattern("sobol"), Pattern::Sobol);
  EXPECT_FALSE(parsePattern("Halton").has_value());
  EXPECT_FALSE(parsePattern("").has_value());
  EXPECT_FALSE(parsePattern("halton-relaxed ").has_value());
}

TEST(Patterns, EveryPatternIsProgressive) {
  for (Pattern p : {Pattern::Halton, Pattern::HaltonRelaxed, Pattern::Sobol}) {
    const std::vector<glm::dvec2> all = generatePattern(p, 3000);
    for (std::size_t n : {0u, 1u, 7u, 8u, 9u, 100u, 216u, 1943u, 1944u, 1945u, 2500u}) {
      const std::vector<glm::dvec2> pre = generatePattern(p, n);
      ASSERT_EQ(pre.size(), n);
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(pre[i], all[i]) << patternName(p) << " " << n;
    }
  }
}

// ---- Relaxed Halton ---------------------------------------------------------------------------

double minDistance(std::span<const glm::dvec2> pts) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    for (std::size_t j = i + 1; j < pts.size(); ++j) {
      const glm::dvec2 d = pts[i] - pts[j];
      best = std::min(best, d.x * d.x + d.y * d.y);
    }
  }
  return std::sqrt(best);
}

// Star discrepancy estimated on a 128 x 128 grid of anchored boxes [0,u) x [0,v):
// max |#{p in box}/N - u v|.
double gridStarDiscrepancy(std::span<const glm::dvec2> pts) {
  constexpr std::size_t g = 128;
  std::vector<double> cum((g + 1) * (g + 1), 0.0);
  for (const glm::dvec2& p : pts) {
    const auto ix = static_cast<std::size_t>(p.x * g);
    const auto iy = static_cast<std::size_t>(p.y * g);
    cum[(iy + 1) * (g + 1) + ix + 1] += 1.0;
  }
  double worst = 0.0;
  for (std::size_t y = 1; y <= g; ++y) {
    for (std::size_t x = 1; x <= g; ++x) {
      double& c = cum[y * (g + 1) + x];
      c += cum[(y - 1) * (g + 1) + x] + cum[y * (g + 1) + x - 1] - cum[(y - 1) * (g + 1) + x - 1];
      const double area = static_cast<double>(x * y) / (g * g);
      worst = std::max(worst, std::abs(c / static_cast<double>(pts.size()) - area));
    }
  }
  return worst;
}

// ctest runs every test in its own process, so this is the table's first use: four threads
// racing to build it must all get the same table, equal to a fresh build.
TEST(HaltonRelaxed, ConcurrentFirstUseAgrees) {
  std::vector<std::vector<glm::dvec2>> got(4);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < got.size(); ++t)
    threads.emplace_back([&got, t] { got[t] = generatePattern(Pattern::HaltonRelaxed, 2000); });
  for (std::thread& th : threads) th.join();
  const std::vector<glm::dvec2> fresh = computeRelaxedHalton();
  for (const std::vector<glm::dvec2>& g : got) {
    ASSERT_EQ(g.size(), 2000u);
    for (std::size_t i = 0; i < fresh.size(); ++i) ASSERT_EQ(g[i], fresh[i]) << i;
  }
}

TEST(HaltonRelaxed, DeterministicInRangeAndHaltonPastTheLimit) {
  ASSERT_EQ(relaxedPatternLimit(), 1944u);
  const std::vector<glm::dvec2> cached = generatePattern(Pattern::HaltonRelaxed, 4000);
  const std::vector<glm::dvec2> fresh = computeRelaxedHalton();
  ASSERT_EQ(fresh.size(), relaxedPatternLimit());
  std::size_t moved = 0;
  for (std::size_t i = 0; i < cached.size(); ++i) {
    const glm::dvec2& p = cached[i];
    ASSERT_TRUE(p.x >= 0.0 && p.x < 1.0 && p.y >= 0.0 && p.y < 1.0) << i;
    if (i < fresh.size()) {
      ASSERT_EQ(p, fresh[i]) << i;
      if (p != halton(i)) ++moved;
    } else {
      ASSERT_EQ(p, halton(i)) << i;
    }
  }
  EXPECT_GT(moved, relaxedPatternLimit() * 9 / 10);
}

// Blue noise: at the block boundaries from 72 on, the minimum pairwise distance is at least 1.5x
// Halton's (measured 1.70-2.20x); at other prefix lengths (a block partly revealed) at least
// 1.25x from N = 100 on (measured 1.28-2.27x) and 0.9x below (30 points: 0.95x).
// Uniformity: a relaxed set is lattice-like, and any lattice-like set has a star discrepancy of
// order half a spacing from its boundary rows: the centred k x k grid has D* ~ 1/(2k), from the
// box [0, 1/(2k)+) x [0,1) holding a whole column. Relaxation must not be worse than 1.2x that,
// D* <= 0.6/sqrt(N) (N >= 24; 8 points get 0.75/sqrt(N)), and must stay below 3/4 of the mean
// D* of uniform random points. (Halton itself is lower, O(log^2 N / N), at its best lengths.)
TEST(HaltonRelaxed, LargerMinimumDistanceAndBoundedDiscrepancy) {
  const std::vector<glm::dvec2> relaxed = generatePattern(Pattern::HaltonRelaxed, 1944);
  const std::vector<glm::dvec2> plain = generatePattern(Pattern::Halton, 1944);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (std::size_t n : {8u, 24u, 72u, 216u, 648u, 1944u, 30u, 100u, 150u, 300u, 500u, 1000u,
                        1500u}) {
    const std::span<const glm::dvec2> r(relaxed.data(), n);
    const std::span<const glm::dvec2> h(plain.data(), n);
    const double dr = minDistance(r);
    const double dh = minDistance(h);
    const double spacing = 1.0 / std::sqrt(static_cast<double>(n));
    double random = 0.0;
    for (int t = 0; t < 16; ++t) {
      std::vector<glm::dvec2> u(n);
      for (glm::dvec2& p : u) p = {U(rng), U(rng)};
      random += gridStarDiscrepancy(u) / 16.0;
    }
    const double sr = gridStarDiscrepancy(r);
    const double sh = gridStarDiscrepancy(h);
    std::printf("N=%4zu  min distance * sqrt(N): relaxed %.3f halton %.3f (x%.2f);  star "
                "discrepancy * sqrt(N): relaxed %.3f halton %.3f random %.3f\n",
                n, dr / spacing, dh / spacing, dr / dh, sr / spacing, sh / spacing,
                random / spacing);
    const bool boundary = n == 8 || n == 24 || n == 72 || n == 216 || n == 648 || n == 1944;
    EXPECT_GE(dr, (boundary ? (n >= 72 ? 1.5 : 1.2) : (n >= 100 ? 1.25 : 0.9)) * dh) << n;
    EXPECT_LE(sr, (n >= 24 ? 0.6 : 0.75) * spacing) << n;
    EXPECT_LE(sr, 0.75 * random) << n;
  }
}

// Voronoi cell areas in the unit square (each point's share of the domain, a light's solid-angle
// share after mapping), by brute force on a grid of ~400 samples per point: independent of the
// relaxation's own 32 samples per point and margin. At the block boundaries relaxation evens
// them out: coefficient of variation <= 0.65x Halton's (measured 0.126-0.131 vs 0.209-0.269)
// and no cell below half the mean (measured >= 0.54; Halton 0.36-0.44).
TEST(HaltonRelaxed, EvensOutVoronoiCellAreas) {
  const std::vector<glm::dvec2> relaxed = generatePattern(Pattern::HaltonRelaxed, 648);
  const std::vector<glm::dvec2> plain = generatePattern(Pattern::Halton, 648);
  struct Areas {
    double cv, minOverMean;
  };
  const auto cellAreas = [](std::span<const glm::dvec2> pts) {
    const std::size_t n = pts.size();
    const auto g = static_cast<std::size_t>(std::sqrt(400.0 * static_cast<double>(n)));
    std::vector<double> area(n, 0.0);
    for (std::size_t y = 0; y < g; ++y) {
      for (std::size_t x = 0; x < g; ++x) {
        const glm::dvec2 q{(static_cast<double>(x) + 0.5) / static_cast<double>(g),
                           (static_cast<double>(y) + 0.5) / static_cast<double>(g)};
        double best = std::numeric_limits<double>::infinity();
        std::size_t bi = 0;
        for (std::size_t i = 0; i < n; ++i) {
          const glm::dvec2 d = pts[i] - q;
          const double d2 = d.x * d.x + d.y * d.y;
          if (d2 < best) {
            best = d2;
            bi = i;
          }
        }
        area[bi] += 1.0;
      }
    }
    const double mean = static_cast<double>(g * g) / static_cast<double>(n);
    double var = 0.0;
    for (double a : area) var += (a - mean) * (a - mean) / static_cast<double>(n);
    return Areas{std::sqrt(var) / mean, *std::min_element(area.begin(), area.end()) / mean};
  };
  for (std::size_t n : {72u, 216u, 648u}) {
    const Areas r = cellAreas(std::span<const glm::dvec2>(relaxed.data(), n));
    const Areas h = cellAreas(std::span<const glm::dvec2>(plain.data(), n));
    std::printf("N=%zu Voronoi areas: CV relaxed %.3f halton %.3f; min/mean relaxed %.2f "
                "halton %.2f\n", n, r.cv, h.cv, r.minOverMean, h.minOverMean);
    EXPECT_LE(r.cv, 0.65 * h.cv) << n;
    EXPECT_GE(r.minOverMean, 0.5) << n;
  }
}

}  // namespace
}  // namespace ls
