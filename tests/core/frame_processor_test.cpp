// FrameProcessor (common/core/src/frame_processor.cpp): the one per-frame path equals sampling
// and filtering done by hand, levels are the rescaled prefixes, hold() repeats the last input,
// and nothing is allocated per frame once warm.
#include "ls/core/frame_processor.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/warp_test_maps.h"


#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
namespace {
std::atomic<std::size_t> gAllocations{0};
}  // namespace

void* operator new(std::size_t n) {
  ++gAllocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace ls {
namespace {

constexpr std::uint64_t kPeriod = 47'619'048;  // 21 fps

FrameProcessorOptions optionsFor(Method m, std::size_t n, FilterKind k) {
  FrameProcessorOptions o;
  o.sample = {n, m, Pattern::Halton};
  o.filter.fps = 21.0;
  o.filter.kind = k;
  return o;
}

// A sun that moves a little every frame.
PolarMap frameAt(int t) {
  return testmaps::sunSky(0.3 + 0.02 * t, 0.7, 0.05, 2e3, 90, 30);
}

void expectSame(const LightSet& a, const LightSet& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.direction[i], b.direction[i]) << i;
    ASSERT_EQ(a.rgb[i], b.rgb[i]) << i;
  }
}

TEST(FrameProcessor, EqualsSamplingThenFilteringByHand) {
  for (Method m : {Method::Havran, Method::Standard, Method::MedianCut}) {
    for (FilterKind k : {FilterKind::PaperFir21Hz, FilterKind::Iir, FilterKind::None}) {
      const FrameProcessorOptions o = optionsFor(m, 72, k);
      FrameProcessor p(o);
      TemporalFilter filter(o.filter);
      for (int t = 0; t < 12; ++t) {
        const PolarMap map = frameAt(t);
        const std::uint64_t time = static_cast<std::uint64_t>(t) * kPeriod;
        const FrameLights& got = p.process(map, time);
        const SampleResult r = sampleLights(map, o.sample);
        const LightSet want = filter.process(r.lights, r.lights.totalRgb(), time);
        expectSame(got.lights, want);
        EXPECT_EQ(got.captureTimeNs, time);
        EXPECT_EQ(got.mapPower, r.totalRgb);
      }
      EXPECT_EQ(p.frames(), 12u);
      EXPECT_DOUBLE_EQ(p.delayFrames(), filter.delayFrames());
    }
  }
}

TEST(FrameProcessor, LevelsAreRescaledPrefixesOfTheWholeList) {
  FrameProcessorOptions o = optionsFor(Method::Havran, 216, FilterKind::PaperFir21Hz);
  o.weighting = Weighting::Equal;
  o.levels = {8, 24, 72, 216, 1000};
  FrameProcessor p(o);
  for (int t = 0; t < 5; ++t) {
    const FrameLights& f = p.process(frameAt(t), static_cast<std::uint64_t>(t) * kPeriod);
    ASSERT_EQ(f.levels.size(), 5u);
    for (const LightLevel& level : f.levels) {
      const LightSet want = f.lights.prefix(level.count);
      EXPECT_LE(level.count, 216u);
      expectSame(level.lights, want);
      EXPECT_TRUE(level.extent.empty());  // samples, not cells: extents unknown
      // Each level is a whole decomposition: sampled lights have equal luminance, so a prefix
      // carries the frame's luminous power; the filter's per-channel power scaling leaves the
      // luminances equal to about 1e-4 (lights differ in colour), hence the bound.
      const glm::dvec3 a = level.lights.totalRgb(), b = f.lights.totalRgb();
      const double ya = luminance(a.x, a.y, a.z), yb = luminance(b.x, b.y, b.z);
      EXPECT_NEAR(ya, yb, 1e-3 * yb) << level.count;
    }
  }
}

TEST(FrameProcessor, HoldRepeatsTheLastInputLater) {
  const FrameProcessorOptions o = optionsFor(Method::Havran, 24, FilterKind::PaperFir21Hz);
  FrameProcessor p(o);
  TemporalFilter filter(o.filter);
  EXPECT_TRUE(p.hold(0).lights.empty());  // before any frame: nothing to hold
  p.reset();
  filter.reset();
  const PolarMap a = frameAt(0), b = frameAt(5);
  const SampleResult ra = sampleLights(a, o.sample), rb = sampleLights(b, o.sample);
  p.process(a, 0);
  filter.process(ra.lights, ra.lights.totalRgb(), 0);
  p.process(b, kPeriod);
  filter.process(rb.lights, rb.lights.totalRgb(), kPeriod);
  for (std::uint64_t k = 2; k < 8; ++k) {
    const LightSet want = filter.process(rb.lights, rb.lights.totalRgb(), k * kPeriod);
    expectSame(p.hold(k * kPeriod).lights, want);
  }
  EXPECT_EQ(p.frames(), 2u);
}

TEST(FrameProcessor, NoAllocationPerFrameAfterWarmUp) {
  for (Weighting weighting : {Weighting::Equal, Weighting::Cells})
  for (Method m : {Method::Havran, Method::Standard}) {
    for (FilterKind k : {FilterKind::PaperFir21Hz, FilterKind::Iir, FilterKind::None}) {
      FrameProcessorOptions o = optionsFor(m, 1024, k);
      o.levels = {8, 24, 72, 216, 648};
      o.weighting = weighting;
      FrameProcessor p(o);
      std::vector<PolarMap> maps;
      for (int t = 0; t < 4; ++t) maps.push_back(frameAt(t));
      maps.push_back(PolarMap(90, 30));  // a black frame too
      p.process(maps[0], 0);
      const std::size_t before = gAllocations.load();
      for (int t = 1; t < 40; ++t) {
        const FrameLights& f = p.process(maps[static_cast<std::size_t>(t) % maps.size()],
                                         static_cast<std::uint64_t>(t) * kPeriod);
        ASSERT_EQ(f.lights.size(), 1024u);
      }
      p.hold(41 * kPeriod);
      EXPECT_EQ(gAllocations.load(), before) << methodName(m) << " kind " << int(k);
    }
  }
}

TEST(FrameProcessor, ExtremesGiveFiniteLists) {
  FrameProcessorOptions o = optionsFor(Method::Havran, 72, FilterKind::PaperFir21Hz);
  o.levels = {1, 8, 72};  // cell-weighted (the default weighting)
  FrameProcessor p(o);
  std::vector<PolarMap> maps = {PolarMap(90, 30), testmaps::hotCell(3, 0, 1e8, 90, 30),
                                testmaps::randomMap(5, -8, 8, 0.3, 90, 30)};
  PolarMap nan(90, 30);
  nan.cell(0, 0)[1] = std::nanf("");
  nan.cell(4, 2)[0] = -1.0f;
  maps.push_back(nan);
  std::uint64_t t = 0;
  for (const PolarMap& m : maps) {
    const FrameLights& f = p.process(m, t += kPeriod);
    ASSERT_EQ(f.lights.size(), 72u);
    for (std::size_t i = 0; i < f.lights.size(); ++i) {
      for (int c = 0; c < 3; ++c) {
        ASSERT_TRUE(std::isfinite(f.lights.rgb[i][c]));
        ASSERT_GE(f.lights.rgb[i][c], 0.0f);
        ASSERT_TRUE(std::isfinite(f.lights.direction[i][c]));
      }
    }
    for (const LightLevel& level : f.levels) {
      ASSERT_EQ(level.lights.size(), level.count);
      for (std::size_t i = 0; i < level.lights.size(); ++i) {
        for (int c = 0; c < 3; ++c) {
          ASSERT_TRUE(std::isfinite(level.lights.rgb[i][c]));
          ASSERT_GE(level.lights.rgb[i][c], 0.0f);
          ASSERT_TRUE(std::isfinite(level.lights.direction[i][c]));
        }
      }
    }
  }
}

TEST(FrameProcessor, WeightingNames) {
  EXPECT_EQ(weightingName(Weighting::Equal), "equal");
  EXPECT_EQ(weightingName(Weighting::Cells), "cells");
  ASSERT_TRUE(weightingFromName("equal").ok());
  ASSERT_TRUE(weightingFromName("cells").ok());
  EXPECT_EQ(weightingFromName("cells").value(), Weighting::Cells);
  EXPECT_FALSE(weightingFromName("cells?").ok());
}

TEST(FrameProcessor, CellLevelsAreCellWeightedGeneratorsFilteredPerLight) {
  FrameProcessorOptions o = optionsFor(Method::Havran, 216, FilterKind::PaperFir21Hz);
  o.levels = {8, 72, 216};
  o.weighting = Weighting::Cells;
  FrameProcessor p(o);
  TemporalFilterOptions lo = o.filter;
  lo.perLightPower = true;
  lo.perLightExtent = true;
  std::vector<TemporalFilter> filters(3, TemporalFilter(lo));
  std::vector<std::vector<glm::vec3>> generators(3);
  std::vector<LightSet> raw(3);
  TemporalFilter whole(o.filter);
  CellWeighter cells(90, 30);
  const float cosFollow = static_cast<float>(std::cos(o.cellFollowDeg * 3.14159265358979 / 180.0));
  std::size_t followed = 0, stayed = 0;
  for (int t = 0; t < 8; ++t) {
    const PolarMap map = frameAt(t);
    const std::uint64_t time = static_cast<std::uint64_t>(t) * kPeriod;
    const FrameLights& f = p.process(map, time);
    const SampleResult r = sampleLights(map, o.sample);
    // The whole list stays the equal-power progressive one.
    expectSame(f.lights, whole.process(r.lights, r.lights.totalRgb(), time));
    // The levels' positions: the same sampling of the tempered density.
    PolarMap tempered;
    temperMap(map, o.cellSampleExponent, tempered);
    SampleOptions so = o.sample;
    so.count = 216;
    const SampleResult rc = sampleLights(tempered, so);
    ASSERT_EQ(f.levels.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
      const std::size_t n = o.levels[k];
      // The generators: the tempered sampled positions at the start; then each light's new sampled
      // position where it moved by at most cellFollowDeg, else its last cell centroid.
      std::vector<glm::vec3>& g = generators[k];
      if (t == 0) {
        g.assign(rc.lights.direction.begin(), rc.lights.direction.begin() + static_cast<long>(n));
      } else {
        for (std::size_t i = 0; i < n; ++i) {
          const bool follow = glm::dot(rc.lights.direction[i], g[i]) >= cosFollow;
          g[i] = follow ? rc.lights.direction[i] : raw[k].direction[i];
          ++(follow ? followed : stayed);
        }
      }
      raw[k] = cells.weight(map, g);
      // Lights and extents (each light's cell's spread) filtered together.
      LightSet lights;
      std::vector<float> extent;
      filters[k].process(raw[k], cells.extents(), r.totalRgb, time, lights, extent);
      expectSame(f.levels[k].lights, lights);
      EXPECT_EQ(f.levels[k].extent, extent);
      ASSERT_EQ(f.levels[k].extent.size(), n);
      for (const float e : f.levels[k].extent) EXPECT_TRUE(e >= 0.0f && e <= 2.0f);
      EXPECT_EQ(f.levels[k].count, n);
      // Every level carries the same filtered power as the whole list.
      const glm::dvec3 sum = f.levels[k].lights.totalRgb(), all = f.lights.totalRgb();
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(sum[c], all[c], 1e-4 * all[c]);
    }
    // The SH of the frame is the map's.
    const ShCoefficients sh = projectSh(map);
    for (std::size_t k = 0; k < 9; ++k) EXPECT_EQ(f.sh[k], sh[k]);
  }
  EXPECT_GT(followed, 0u);  // both rules were exercised
  EXPECT_GT(stayed, 0u);
}

// Work only for what is taken (issue 18): the levels not demanded are not computed, the others
// are exactly what a processor computing everything gives, and a level taken again starts as
// at a first frame.
TEST(FrameProcessor, ComputesOnlyTheDemandedLevels) {
  FrameProcessorOptions o;
  o.sample.count = 216;
  o.levels = {8, 24, 72, 216};
  o.weighting = Weighting::Cells;
  FrameProcessor all(o), some(o);
  const bool only72[] = {false, false, true, false};
  some.setDemand(false, only72);
  for (int f = 0; f < 6; ++f) {
    const PolarMap map = testmaps::sunSky(1.0 + 0.01 * f, 0.6, 0.05, 5e3);
    const FrameLights& a = all.process(map, 1000u * static_cast<std::uint64_t>(f));
    const FrameLights& b = some.process(map, 1000u * static_cast<std::uint64_t>(f));
    EXPECT_TRUE(a.lightsComputed);
    EXPECT_FALSE(b.lightsComputed);
    for (std::size_t k = 0; k < o.levels.size(); ++k) EXPECT_EQ(b.levels[k].computed, only72[k]);
    EXPECT_EQ(b.levels[2].lights.rgb, a.levels[2].lights.rgb) << f;
    EXPECT_EQ(b.levels[2].lights.direction, a.levels[2].lights.direction) << f;
    EXPECT_EQ(b.sh, a.sh);
  }
  // Level 8 taken from frame 6 on starts afresh: its lights are a new processor's first frame.
  const PolarMap map = testmaps::sunSky(1.2, 0.6, 0.05, 5e3);
  const bool with8[] = {true, false, true, false};
  some.setDemand(false, with8);
  const FrameLights& b = some.process(map, 6000u);
  FrameProcessor fresh(o);
  const FrameLights& c = fresh.process(map, 6000u);
  ASSERT_TRUE(b.levels[0].computed);
  EXPECT_EQ(b.levels[0].lights.rgb, c.levels[0].lights.rgb);
  EXPECT_EQ(b.levels[0].lights.direction, c.levels[0].lights.direction);
  // The power every level carries is the map's, whichever lists are computed.
  const glm::dvec3 sum = b.levels[0].lights.totalRgb();
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(sum[ch], c.mapPower[ch], 1e-5 * c.mapPower[ch]);
}

}  // namespace
}  // namespace ls
