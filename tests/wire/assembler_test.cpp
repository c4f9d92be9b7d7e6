// FrameAssembler: exact prefixes, out-of-order, duplicate, missing and old layers.
#include "ls/wire/assembler.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/lights.h"

namespace ls::wire {
namespace {

std::vector<DecodedLayer> frameLayers(std::uint64_t seq, std::size_t n = 256,
                                      Method method = Method::Havran) {
  SampleOptions opt;
  opt.count = n;
  opt.method = method;
  const LightSet lights = sampleLights(testmaps::sunSky(1.0, 0.5, 0.05, 3000.0), opt).lights;
  FrameMeta meta;
  meta.streamId = "cam0";
  meta.sequence = seq;
  auto enc = encodeFrame(lights, meta);
  EXPECT_TRUE(enc.ok());
  std::vector<DecodedLayer> out;
  for (const EncodedLayer& l : enc.value()) {
    auto d = decodeLayer(l.bytes);
    EXPECT_TRUE(d.ok());
    out.push_back(std::move(d).value());
  }
  return out;
}

LightSet concat(const std::vector<DecodedLayer>& layers) {
  LightSet all;
  for (const DecodedLayer& l : layers)
    for (std::size_t i = 0; i < l.lights.size(); ++i) all.push(l.lights.direction[i], l.lights.rgb[i]);
  return all;
}

TEST(FrameAssembler, LayersZeroToKAreExactlyThePrefix) {
  for (const Method method : {Method::Havran, Method::MedianCut})
    for (const std::size_t n : {5u, 8u, 100u, 256u, 1944u}) {
      const std::vector<DecodedLayer> layers = frameLayers(1, n, method);
      const LightSet whole = concat(layers);
      ASSERT_EQ(whole.size(), n);
      const std::vector<std::size_t> ends = layerBoundaries(n);
      FrameAssembler a;
      for (std::size_t k = 0; k < layers.size(); ++k) {
        EXPECT_EQ(a.add(layers[k]), FrameAssembler::AddResult::Accepted);
        const auto f = a.frame();
        ASSERT_TRUE(f);
        EXPECT_EQ(f->layers, static_cast<int>(k) + 1);
        const LightSet want = whole.prefix(ends[k]);
        // Bitwise: the same lights, scaled by N / n_k exactly as LightSet::prefix
        EXPECT_EQ(f->lights.direction, want.direction);
        EXPECT_EQ(f->lights.rgb, want.rgb);
        EXPECT_EQ(f->estimatedError, layers[0].layerError[k]);
        EXPECT_EQ(f->lightCount, n);
      }
      EXPECT_TRUE(a.complete());
      // Asking for fewer layers gives the shorter prefix
      const auto two = a.frame(2);
      if (layers.size() >= 2) {
        ASSERT_TRUE(two);
        EXPECT_EQ(two->lights.rgb, whole.prefix(ends[1]).rgb);
      }
    }
}

TEST(FrameAssembler, PrefixKeepsPowerOfTheWholeFrame) {
  const std::vector<DecodedLayer> layers = frameLayers(3, 1944);
  FrameAssembler a;
  for (const DecodedLayer& l : layers) ASSERT_EQ(a.add(l), FrameAssembler::AddResult::Accepted);
  for (int k = 1; k <= static_cast<int>(layers.size()); ++k) {
    const auto f = a.frame(k);
    ASSERT_TRUE(f);
    const glm::dvec3 sum = f->lights.totalRgb();
    // Importance-sampled lights: every rescaled prefix carries the whole frame's luminance
    EXPECT_NEAR(luminance(sum.x, sum.y, sum.z), luminance(f->totalRgb.x, f->totalRgb.y, f->totalRgb.z),
                1e-3 * luminance(f->totalRgb.x, f->totalRgb.y, f->totalRgb.z)) << k;
  }
}

TEST(FrameAssembler, OutOfOrderLayers) {
  const std::vector<DecodedLayer> layers = frameLayers(7);
  ASSERT_EQ(layers.size(), 5u);
  FrameAssembler a;
  EXPECT_FALSE(a.frame());
  EXPECT_EQ(a.add(layers[2]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.completeLayers(), 0);
  EXPECT_FALSE(a.frame());  // layer 0 missing: nothing usable
  EXPECT_EQ(a.add(layers[0]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.completeLayers(), 1);  // 0 present, 1 missing: only layer 0 counts
  EXPECT_EQ(a.frame()->lights.size(), 8u);
  EXPECT_EQ(a.add(layers[4]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.add(layers[1]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.completeLayers(), 3);
  EXPECT_FALSE(a.complete());
  EXPECT_EQ(a.add(layers[3]), FrameAssembler::AddResult::Accepted);
  EXPECT_TRUE(a.complete());
  EXPECT_EQ(a.frame()->lights.rgb, concat(layers).rgb);  // N / N = 1
}

TEST(FrameAssembler, RandomOrderAlwaysGivesTheSameFrame) {
  std::vector<DecodedLayer> layers = frameLayers(9, 1944);
  const LightSet whole = concat(layers);
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    std::shuffle(layers.begin(), layers.end(), rng);
    FrameAssembler a;
    for (const DecodedLayer& l : layers) ASSERT_EQ(a.add(l), FrameAssembler::AddResult::Accepted);
    ASSERT_TRUE(a.complete());
    EXPECT_EQ(a.frame()->lights.direction, whole.direction);
  }
}

TEST(FrameAssembler, DuplicatesAndOldLayersAreDropped) {
  const std::vector<DecodedLayer> f1 = frameLayers(1);
  const std::vector<DecodedLayer> f2 = frameLayers(2);
  FrameAssembler a;
  EXPECT_EQ(a.add(f1[0]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.add(f1[0]), FrameAssembler::AddResult::Duplicate);
  EXPECT_EQ(a.add(f1[1]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.completeLayers(), 2);
  // A newer frame replaces the partial older one, even starting with a later layer
  EXPECT_EQ(a.add(f2[3]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.sequence(), 2u);
  EXPECT_EQ(a.completeLayers(), 0);
  EXPECT_EQ(a.add(f1[2]), FrameAssembler::AddResult::Stale);  // old layers never mix in
  EXPECT_EQ(a.add(f1[0]), FrameAssembler::AddResult::Stale);
  EXPECT_EQ(a.completeLayers(), 0);
  EXPECT_EQ(a.add(f2[0]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.frame()->meta.sequence, 2u);
  EXPECT_EQ(a.frame()->lights.direction,
            std::vector<glm::vec3>(f2[0].lights.direction.begin(), f2[0].lights.direction.end()));
  // Missing layer 1: the frame stays at layer 0 however many later layers arrive
  EXPECT_EQ(a.add(f2[2]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.add(f2[4]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.completeLayers(), 1);
  EXPECT_EQ(a.frame()->lights.size(), 8u);
  // A restarted server counts from 0 again: reset() accepts it
  a.reset();
  EXPECT_FALSE(a.sequence());
  EXPECT_EQ(a.add(f1[0]), FrameAssembler::AddResult::Accepted);
}

TEST(FrameAssembler, InconsistentLayersOfOneSequenceAreRejected) {
  const std::vector<DecodedLayer> a256 = frameLayers(5, 256);
  const std::vector<DecodedLayer> a100 = frameLayers(5, 100);  // same sequence, other N
  const std::vector<DecodedLayer> a250 = frameLayers(5, 250);  // same layer count, other N
  FrameAssembler a;
  EXPECT_EQ(a.add(a256[0]), FrameAssembler::AddResult::Accepted);
  EXPECT_EQ(a.add(a100[1]), FrameAssembler::AddResult::Inconsistent);
  EXPECT_EQ(a.add(a250[1]), FrameAssembler::AddResult::Inconsistent);
  EXPECT_EQ(a.completeLayers(), 1);
}

}  // namespace
}  // namespace ls::wire
