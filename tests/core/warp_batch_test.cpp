// The warps' fast paths: the batched sampling equals the single-sample path bit for bit (with
// and without radiance, every block remainder, black and tiny maps), sampleLights through the
// batch keeps the single-sample lights, and the branch-free sine/cosine (fast_trig.h) is
// accurate over the whole range and at the quadrant edges.
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/fast_trig.h"
#include "ls/core/lights.h"
#include "ls/core/mapping.h"
#include "ls/core/warp.h"

namespace ls {
namespace {

std::vector<glm::dvec2> randomPoints(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<glm::dvec2> pts(n);
  for (glm::dvec2& p : pts) p = {U(rng), U(rng)};
  // The square's corners, centre, edges and diagonals (the concentric map's seams)
  for (double v : {0.0, 0.25, 0.5, 0.75, 1.0})
    for (double w : {0.0, 0.5, 1.0, v, 1.0 - v}) pts.push_back({v, w});
  return pts;
}

template <class Warp>
void expectBatchEqualsSingle(const PolarMap& map, std::size_t n, std::uint64_t seed) {
  const Warp warp(map);
  const std::vector<glm::dvec2> pts = randomPoints(n, seed);
  std::vector<WarpSample> batch(pts.size()), batchR(pts.size());
  std::vector<glm::dvec3> radiance(pts.size());
  warp.sampleBatch(pts, batch);
  warp.sampleBatch(pts, batchR, radiance);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const WarpSample one = warp.sample(pts[i]);
    glm::dvec3 rgb;
    const WarpSample oneR = warp.sample(pts[i], rgb);
    ASSERT_EQ(batch[i].direction, one.direction) << i << " " << pts[i].x << " " << pts[i].y;
    ASSERT_EQ(batch[i].pdf, one.pdf) << i;
    ASSERT_EQ(batchR[i].direction, oneR.direction) << i;
    ASSERT_EQ(batchR[i].pdf, oneR.pdf) << i;
    ASSERT_EQ(radiance[i], rgb) << i;
  }
}

template <class Warp>
class WarpBatchTest : public ::testing::Test {};
using WarpTypes = ::testing::Types<HavranWarp, StandardWarp>;
TYPED_TEST_SUITE(WarpBatchTest, WarpTypes);

TYPED_TEST(WarpBatchTest, BatchEqualsSingleSampleBitForBit) {
  const PolarMap sun = testmaps::sunSky(2.0, 0.6, 0.05, 5e4);
  // sizes around the block lengths (partial last blocks) and a long run
  for (std::size_t n : {std::size_t{1}, std::size_t{15}, std::size_t{17}, std::size_t{4000}})
    expectBatchEqualsSingle<TypeParam>(sun, n, 3 + n);
  expectBatchEqualsSingle<TypeParam>(testmaps::randomMap(5, -8.0, 8.0), 3000, 11);
  expectBatchEqualsSingle<TypeParam>(testmaps::hotCell(17, 40), 500, 12);
  expectBatchEqualsSingle<TypeParam>(testmaps::uniformMap(1, 1), 200, 13);
  expectBatchEqualsSingle<TypeParam>(testmaps::uniformMap(5, 3), 200, 14);
  expectBatchEqualsSingle<TypeParam>(PolarMap(kDefaultPolarWidth, kDefaultPolarHeight), 200, 15);
}

TYPED_TEST(WarpBatchTest, EmptySpansAndShortRadianceAreSafe) {
  const PolarMap map = testmaps::skyGradient();
  const TypeParam warp(map);
  warp.sampleBatch({}, {});
  const std::vector<glm::dvec2> pts = randomPoints(40, 21);
  std::vector<WarpSample> out(pts.size());
  std::vector<glm::dvec3> shortRadiance(3, glm::dvec3(-1.0));
  warp.sampleBatch(pts, out, shortRadiance);  // too short: ignored, left untouched
  for (const glm::dvec3& c : shortRadiance) EXPECT_EQ(c, glm::dvec3(-1.0));
  for (std::size_t i = 0; i < pts.size(); ++i)
    EXPECT_EQ(out[i].direction, warp.sample(pts[i]).direction);
}

// sampleLights goes through sampleBatch: the same directions as warping each point alone.
TYPED_TEST(WarpBatchTest, SampleLightsDirectionsAreTheSingleSampleDirections) {
  const PolarMap map = testmaps::sunSky(4.0, 1.0, 0.08, 2e3);
  const TypeParam warp(map);
  const std::vector<glm::dvec2> pts = randomPoints(1000, 31);
  const LightSet set = sampleLights(warp, pts, testmaps::mapTotalRgb(map));
  ASSERT_EQ(set.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    ASSERT_EQ(set.direction[i], glm::vec3(warp.sample(pts[i]).direction)) << i;
}

// sinCosTurns against std::sin / std::cos of 2pi t (long double reference for the argument):
// dense over [-2, 2] turns, and at the quadrant edges where the reduction switches.
TEST(FastTrig, SinCosTurnsMatchesLibm) {
  double worst = 0.0;
  auto check = [&worst](double t) {
    const long double phi = 2.0L * 3.14159265358979323846264338327950288L * t;
    const double s = static_cast<double>(std::sin(phi)), c = static_cast<double>(std::cos(phi));
    const SinCos sc = sinCosTurns(t);
    worst = std::max({worst, std::abs(sc.sin - s), std::abs(sc.cos - c)});
    ASSERT_NEAR(sc.sin * sc.sin + sc.cos * sc.cos, 1.0, 1e-15) << t;
  };
  const int n = 400000;
  for (int i = 0; i <= n; ++i) check(-2.0 + 4.0 * i / n);
  for (int q = -8; q <= 8; ++q)
    for (double e : {0.0, 1e-17, 1e-12, 1e-6, 0.125}) {
      check(q / 8.0 + e);
      check(q / 8.0 - e);
      check(std::nextafter(q / 8.0, 10.0));
      check(std::nextafter(q / 8.0, -10.0));
    }
  EXPECT_LT(worst, 4e-16);  // a few ulp of values <= 1
  // exact points
  EXPECT_EQ(sinCosTurns(0.0).sin, 0.0);
  EXPECT_EQ(sinCosTurns(0.0).cos, 1.0);
  EXPECT_EQ(sinCosTurns(0.25).sin, 1.0);
  EXPECT_EQ(sinCosTurns(0.5).cos, -1.0);
  EXPECT_EQ(sinCosTurns(0.75).sin, -1.0);
}

TEST(FastTrig, RotateSmallMatchesLibm) {
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> A(0.0, kTwoPi), D(-0.05, 0.05);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double a = A(rng), d = D(rng);
    const SinCos sc = rotateSmall({std::sin(a), std::cos(a)}, d);
    const long double phi = static_cast<long double>(a) + d;
    worst = std::max({worst, std::abs(sc.sin - static_cast<double>(std::sin(phi))),
                      std::abs(sc.cos - static_cast<double>(std::cos(phi)))});
  }
  EXPECT_LT(worst, 1e-15);
  const SinCos same = rotateSmall({0.6, 0.8}, 0.0);
  EXPECT_EQ(same.sin, 0.6);
  EXPECT_EQ(same.cos, 0.8);
}

// The fast azimuth agrees with the textbook direction of the sampled (phi): the warps' samples
// stay unit and their invert round trips, on a map wide enough for the column table (W = 720)
// and one below it (W = 100, the plain sinCosTurns path).
TYPED_TEST(WarpBatchTest, TableAndPlainAzimuthPathsRoundTrip) {
  for (int w : {720, 100}) {
    const PolarMap map = testmaps::skyGradient(w, 45);
    const TypeParam warp(map);
    const std::vector<glm::dvec2> pts = randomPoints(3000, 51);
    for (std::size_t i = 0; i < 3000; ++i) {  // interior points only (the seams are ambiguous)
      const glm::dvec2& u = pts[i];
      const WarpSample ws = warp.sample(u);
      ASSERT_NEAR(ws.direction.x * ws.direction.x + ws.direction.y * ws.direction.y +
                      ws.direction.z * ws.direction.z,
                  1.0, 1e-14);
      const glm::dvec2 back = warp.invert(ws.direction);
      ASSERT_NEAR(back.x, u.x, 1e-7) << w << " " << u.x << " " << u.y;
      ASSERT_NEAR(back.y, u.y, 1e-7) << w << " " << u.x << " " << u.y;
    }
  }
}

}  // namespace
}  // namespace ls
