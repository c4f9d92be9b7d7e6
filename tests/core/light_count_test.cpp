// The light-count search (common/core/src/light_count.cpp): the chosen N reaches the target and
// no smaller Halton-friendly count does; errors are recomputed here from reference.h directly.
#include "ls/core/light_count.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/cell_weights.h"
#include "ls/core/reference.h"

namespace ls {
namespace {

// The metric's error of N lights, straight from reference.h (not through LightErrorMeter); the
// map's reference is computed once per map and metric.
class Errors {
 public:
  Errors(const PolarMap& map, ErrorMetric metric) : map_(map), metric_(metric), irradiance_(map) {
    if (metric == ErrorMetric::Shadow) shadow_ = shadowReference(map, scene_);
  }
  double operator()(SampleOptions o, std::size_t n) const {
    o.count = n;
    const LightSet lights = sampleLights(map_, o).lights;
    if (metric_ == ErrorMetric::Diffuse) return diffuseError(lights, irradiance_, normals_);
    return relativeRmse(shadowEstimate(lights, scene_), shadow_);
  }

 private:
  const PolarMap& map_;
  ErrorMetric metric_;
  IrradianceReference irradiance_;
  std::vector<glm::dvec3> normals_ = referenceNormals();
  ShadowScene scene_;
  std::vector<glm::dvec3> shadow_;
};

bool friendly(std::size_t n) {
  while (n % 2 == 0) n /= 2;
  while (n % 3 == 0) n /= 3;
  return n == 1;
}

TEST(HaltonFriendlyCounts, AreExactlyTheProductsOfPowersOfTwoAndThree) {
  std::vector<std::size_t> expected;
  for (std::size_t n = 5; n <= 400; ++n)
    if (friendly(n)) expected.push_back(n);
  EXPECT_EQ(haltonFriendlyCounts(5, 400), expected);
  EXPECT_EQ(haltonFriendlyCounts(1, 12), (std::vector<std::size_t>{1, 2, 3, 4, 6, 8, 9, 12}));
  EXPECT_TRUE(haltonFriendlyCounts(1, 0).empty());
  EXPECT_TRUE(haltonFriendlyCounts(13, 15).empty());
  const std::size_t huge = std::size_t{1} << 62;
  const std::vector<std::size_t> top = haltonFriendlyCounts(huge, ~std::size_t{0});
  ASSERT_FALSE(top.empty());  // no overflow near the top of the range
  EXPECT_EQ(top.front(), huge);
}

TEST(ErrorMetric, NamesRoundTrip) {
  for (ErrorMetric m : {ErrorMetric::Diffuse, ErrorMetric::Shadow})
    EXPECT_EQ(parseErrorMetric(errorMetricName(m)), m);
  EXPECT_FALSE(parseErrorMetric("Diffuse").has_value());
}

// The meter is the reference's error, computed once.
TEST(LightErrorMeter, EqualsTheReferenceErrors) {
  const PolarMap map = testmaps::sunSky(1.0, 0.6, 0.1, 200.0, 72, 24);
  const SampleOptions o;
  for (ErrorMetric metric : {ErrorMetric::Diffuse, ErrorMetric::Shadow}) {
    const LightErrorMeter meter(map, metric);
    const Errors errorOf(map, metric);
    for (std::size_t n : {4u, 27u}) {
      SampleOptions on = o;
      on.count = n;
      EXPECT_EQ(meter(sampleLights(map, on).lights), errorOf(o, n));
    }
  }
}

// For a target between what the counts achieve, the choice is minimal: it reaches the target,
// and every smaller friendly count misses it.
TEST(ChooseLightCount, IsTheSmallestFriendlyCountThatReachesTheTarget) {
  const PolarMap sun = testmaps::sunSky(1.0, 0.6, 0.1, 200.0, 72, 24);
  const PolarMap overcast = testmaps::skyGradient(72, 24);
  int nonTrivial = 0;
  for (ErrorMetric metric : {ErrorMetric::Diffuse, ErrorMetric::Shadow}) {
    for (const PolarMap* map : {&sun, &overcast}) {
      const Errors errorOf(*map, metric);
      for (Method method : {Method::Havran, Method::Standard}) {
        SampleOptions o;
        o.method = method;
        // A target that 36 lights reach: the answer is at most 36 and depends on the map.
        const double target = errorOf(o, 36);
        const LightCountChoice c = chooseLightCount(*map, o, metric, target, 216);
        SCOPED_TRACE(std::string(errorMetricName(metric)) + " " +
                     std::string(methodName(method)) + (map == &sun ? " sun" : " overcast"));
        ASSERT_TRUE(c.reached);
        EXPECT_TRUE(friendly(c.count));
        EXPECT_LE(c.count, 36u);
        EXPECT_EQ(c.error, errorOf(o, c.count));
        EXPECT_LE(c.error, target);
        const std::vector<std::size_t> smaller = haltonFriendlyCounts(1, c.count - 1);
        for (std::size_t n : smaller) EXPECT_GT(errorOf(o, n), target) << n;
        // The search is not trivially at its first candidate for every case (checked below).
        if (c.count > 1) ++nonTrivial;
      }
    }
  }
  EXPECT_GE(nonTrivial, 6);
}

// A target no count reaches: the least error found, and reached = false.
TEST(ChooseLightCount, UnreachableTargetGivesTheBestCountTried) {
  const PolarMap map = testmaps::sunSky(2.0, 0.9, 0.1, 500.0, 72, 24);
  const SampleOptions o;
  const LightCountChoice c = chooseLightCount(map, o, ErrorMetric::Diffuse, 1e-12, 16);
  EXPECT_FALSE(c.reached);
  double best = INFINITY;
  std::size_t bestN = 0;
  const Errors errorOf(map, ErrorMetric::Diffuse);
  for (std::size_t n : haltonFriendlyCounts(1, 16)) {
    const double e = errorOf(o, n);
    if (e < best) {
      best = e;
      bestN = n;
    }
  }
  EXPECT_EQ(c.count, bestN);
  EXPECT_EQ(c.error, best);
  EXPECT_GT(c.error, 1e-12);
  // maxLights 0 counts as 1: one light.
  EXPECT_EQ(chooseLightCount(map, o, ErrorMetric::Diffuse, 1e-12, 0).count, 1u);
}

// With cell weights the candidates are the cell-integrated lists of the first N positions: the
// choice is minimal among them, and it needs fewer lights than equal power for the same target.
TEST(ChooseLightCount, CellWeightsSearchTheCellListsAndNeedFewerLights) {
  const PolarMap map = testmaps::sunSky(1.0, 0.6, 0.1, 200.0, 72, 24);
  const LightErrorMeter meter(map, ErrorMetric::Diffuse);
  CellWeighter weighter(map.width, map.height);
  // The cell list of n by hand: positions sampled from the tempered density (frame_processor.h).
  PolarMap tempered;
  temperMap(map, FrameProcessorOptions{}.cellSampleExponent, tempered);
  const auto cellError = [&](std::size_t n) {
    SampleOptions o;
    o.count = n;
    return meter(weighter.weight(map, sampleLights(tempered, o).lights.direction));
  };
  FrameProcessorOptions po;
  po.weighting = Weighting::Cells;
  const double target = 0.02;
  const LightCountChoice cells = chooseLightCount(map, po, ErrorMetric::Diffuse, target, 1944);
  ASSERT_TRUE(cells.reached);
  EXPECT_EQ(cells.error, cellError(cells.count));
  for (std::size_t n : haltonFriendlyCounts(1, cells.count - 1)) EXPECT_GT(cellError(n), target) << n;
  po.weighting = Weighting::Equal;
  const LightCountChoice equal = chooseLightCount(map, po, ErrorMetric::Diffuse, target, 1944);
  const LightCountChoice plain = chooseLightCount(map, SampleOptions{}, ErrorMetric::Diffuse, target, 1944);
  EXPECT_EQ(equal.count, plain.count);  // Equal through FrameProcessor is sampleLights
  EXPECT_EQ(equal.error, plain.error);
  ASSERT_TRUE(equal.reached);
  EXPECT_LT(cells.count, equal.count);
}

}  // namespace
}  // namespace ls
