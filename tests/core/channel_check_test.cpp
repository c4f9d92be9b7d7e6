// Single-channel hot regions (channel_check.h): a one-channel hot spot is found with its
// direction, power share and channel; white and real coloured light (tungsten, sodium, a red
// sunset sun, a blue-sky colour) are not; black, NaN, infinite, negative and empty maps give
// nothing; the procedural maps give nothing; detection allocates nothing once sized; a halo
// around a one-channel core does not hide it.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "count_allocations.h"
#include "ls/core/animation.h"
#include "ls/core/channel_check.h"
#include "ls/core/mapping.h"
#include "ls/core/procedural_maps.h"

namespace ls {
namespace {

constexpr double kDeg = kPi / 180.0;

// A plain daylight sky: brighter towards the horizon, bluish.
PolarMap sky() {
  PolarMap m(kDefaultPolarWidth, kDefaultPolarHeight);
  for (int i = 0; i < m.height; ++i)
    for (int j = 0; j < m.width; ++j) {
      const double t = (i + 0.5) / m.height;
      float* c = m.cell(j, i);
      c[0] = static_cast<float>(0.3 + 0.4 * t);
      c[1] = static_cast<float>(0.45 + 0.4 * t);
      c[2] = static_cast<float>(0.8 + 0.3 * t);
    }
  return m;
}

double angleBetween(const glm::dvec3& a, const glm::dvec3& b) {
  const double d = a.x * b.x + a.y * b.y + a.z * b.z;
  return std::acos(std::clamp(d, -1.0, 1.0));
}

// The map's r + g + b power and the power a disc added to it (by difference).
double rgbSum(const glm::dvec3& p) { return p.x + p.y + p.z; }

TEST(ChannelCheck, AOneChannelSunIsFoundWithItsDirectionShareAndChannel) {
  const glm::dvec3 dir = sphericalToDirection(100.0 * kDeg, 50.0 * kDeg);
  for (int channel = 0; channel < 3; ++channel) {
    const PolarMap base = sky();
    PolarMap m = base;
    glm::dvec3 rgb(0.0);
    rgb[channel] = 4000.0;
    addDisc(m, dir, 1.5 * kDeg, rgb);
    const double discPower = rgbSum(totalPower(m)) - rgbSum(totalPower(base));
    const double share = discPower / rgbSum(totalPower(m));
    ASSERT_GT(share, 0.3);  // the set-up: a sun that matters

    const std::vector<SingleChannelRegion> r = findSingleChannelRegions(m);
    ASSERT_EQ(r.size(), 1u) << channelName(channel);
    EXPECT_EQ(r[0].channel, channel);
    EXPECT_LT(angleBetween(r[0].direction, dir), 0.5 * kDeg);
    // The region's core is the disc's cells, sky included under them: its share is the disc's
    // share up to the sky in those few cells and the disc's edge cells below the core's floor.
    EXPECT_NEAR(r[0].powerShare, share, 0.03 * share);
    EXPECT_GT(r[0].channelShare, 0.99);
    EXPECT_GT(r[0].cells, 4u);
    const std::string line = describeSingleChannelRegion(r[0]);
    EXPECT_NE(line.find("single-channel"), std::string::npos) << line;
    EXPECT_NE(line.find(channelName(channel)), std::string::npos) << line;
    EXPECT_NE(line.find("phi 100."), std::string::npos) << line;
  }
}

TEST(ChannelCheck, WhiteAndRealColouredLightsAreNotSingleChannel) {
  const glm::dvec3 dir = sphericalToDirection(230.0 * kDeg, 60.0 * kDeg);
  // Linear Rec. 709 colours of real sources (approximate), scaled to a hot sun: white; tungsten
  // (about 2700 K, r share 0.52); low-pressure sodium's 589 nm line (CIE x 0.5752, y 0.4242 into
  // Rec. 709, negative blue clipped): r 0.84, the most saturated real lamp; high-pressure sodium
  // (0.59); a deep red sunset sun (0.74); a deep blue sky's colour (0.71).
  const glm::dvec3 colours[] = {{1.0, 1.0, 1.0},    {1.0, 0.63, 0.3},  {2.856, 0.562, 0.0},
                                {1.0, 0.55, 0.15},  {1.0, 0.3, 0.05},  {0.1, 0.3, 1.0}};
  for (const glm::dvec3& c : colours) {
    PolarMap m = sky();
    addDisc(m, dir, 1.5 * kDeg, 4000.0 * c);
    EXPECT_TRUE(findSingleChannelRegions(m).empty()) << c.x << " " << c.y << " " << c.z;
  }
  // The rule's margin: a sun 92% in one channel (redder than the bundled sunset's 0.87) is not
  // reported, one 97.5% in it is.
  PolarMap below = sky();
  addDisc(below, dir, 1.5 * kDeg, {3680.0, 320.0, 0.0});
  EXPECT_TRUE(findSingleChannelRegions(below).empty());
  PolarMap above = sky();
  addDisc(above, dir, 1.5 * kDeg, {3900.0, 100.0, 0.0});
  EXPECT_EQ(findSingleChannelRegions(above).size(), 1u);
}

TEST(ChannelCheck, AWarmHaloDoesNotHideABlueOnlyCore) {
  // The bundled park map's damage: a blue-only sun inside its undamaged warm halo (hot too).
  const glm::dvec3 dir = sphericalToDirection(216.0 * kDeg, 79.5 * kDeg);
  PolarMap m = sky();
  addDisc(m, dir, 5.0 * kDeg, {40.0, 34.0, 22.0});
  addDisc(m, dir, 1.0 * kDeg, {0.0, 0.0, 8000.0});
  const std::vector<SingleChannelRegion> r = findSingleChannelRegions(m);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].channel, 2);
  EXPECT_GT(r[0].regionCells, 2 * r[0].cells);  // the halo is hot, but not the core
  EXPECT_LT(angleBetween(r[0].direction, dir), 0.5 * kDeg);
  // The same halo round a warm sun: nothing
  PolarMap warm = sky();
  addDisc(warm, dir, 5.0 * kDeg, {40.0, 34.0, 22.0});
  addDisc(warm, dir, 1.0 * kDeg, {8000.0, 6800.0, 4400.0});
  EXPECT_TRUE(findSingleChannelRegions(warm).empty());
}

TEST(ChannelCheck, ABlueSkyAloneIsNotHot) {
  // A saturated blue sky over black ground: one channel, but nowhere near 10x the mean.
  PolarMap m(kDefaultPolarWidth, kDefaultPolarHeight);
  for (int i = 0; i < m.height / 2; ++i)
    for (int j = 0; j < m.width; ++j) m.cell(j, i)[2] = 1.0f;
  EXPECT_TRUE(findSingleChannelRegions(m).empty());
}

TEST(ChannelCheck, ASmallOneChannelSpotBelowOnePercentIsIgnored) {
  PolarMap m = sky();
  m.cell(10, 40)[0] = 50.0f;  // a hot red cell, far below 1% of the sky's power
  EXPECT_TRUE(findSingleChannelRegions(m).empty());
  // With the floor lowered it is reported.
  SingleChannelOptions o;
  o.minPowerShare = 0.0;
  const std::vector<SingleChannelRegion> r = findSingleChannelRegions(m, o);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].channel, 0);
  EXPECT_EQ(r[0].cells, 1u);
}

TEST(ChannelCheck, RegionsJoinAcrossThePhiSeamAndTheZenith) {
  PolarMap m = sky();
  // Across phi = 0: columns 358, 359, 0, 1 of rows 30-32.
  for (int i = 30; i <= 32; ++i)
    for (int j : {358, 359, 0, 1}) m.cell(j, i)[1] = 3000.0f;
  // Around the zenith: row 0 at opposite azimuths, joined through the pole.
  m.cell(0, 0)[2] = 3.0e5f;
  m.cell(180, 0)[2] = 3.0e5f;
  const std::vector<SingleChannelRegion> r = findSingleChannelRegions(m);
  ASSERT_EQ(r.size(), 2u);
  bool seam = false, zenith = false;
  for (const SingleChannelRegion& x : r) {
    if (x.channel == 1) {
      seam = true;
      EXPECT_EQ(x.cells, 12u);
      EXPECT_LT(angleBetween(x.direction, sphericalToDirection(0.0, 31.5 * kDeg)), 0.2 * kDeg);
    }
    if (x.channel == 2) {
      zenith = true;
      EXPECT_EQ(x.cells, 2u);
      EXPECT_GT(x.direction.z, 0.9999);  // the two opposite cells average to the zenith
    }
  }
  EXPECT_TRUE(seam && zenith);
  EXPECT_GE(r[0].powerShare, r[1].powerShare);  // largest first
}

TEST(ChannelCheck, BlackNonFiniteNegativeAndEmptyMapsGiveNothing) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  PolarMap black(kDefaultPolarWidth, kDefaultPolarHeight);
  EXPECT_TRUE(findSingleChannelRegions(black).empty());
  for (float v : {nan, inf, -inf, -5.0f}) {
    PolarMap m(kDefaultPolarWidth, kDefaultPolarHeight);
    for (float& x : m.rgb) x = v;
    EXPECT_TRUE(findSingleChannelRegions(m).empty()) << v;
    // One channel poisoned everywhere: the other two are what counts (here white sky: nothing).
    PolarMap p = sky();
    for (std::size_t k = 0; k < p.rgb.size(); k += 3) p.rgb[k] = v;
    for (std::size_t k = 2; k < p.rgb.size(); k += 3) p.rgb[k] = p.rgb[k - 1];
    EXPECT_TRUE(findSingleChannelRegions(p).empty()) << v;
  }
  EXPECT_TRUE(findSingleChannelRegions(PolarMap(0, 0)).empty());
  PolarMap wrong(kDefaultPolarWidth, kDefaultPolarHeight);
  wrong.rgb.resize(7, 1.0f);  // a map whose buffer does not match its size
  EXPECT_TRUE(findSingleChannelRegions(wrong).empty());
}

TEST(ChannelCheck, NanCellsDoNotHideOrFakeARegion) {
  // A blue sun with NaN and Inf cells scattered over the map (and in the sun): still one blue
  // region, its share computed without them.
  PolarMap m = sky();
  addDisc(m, sphericalToDirection(10.0 * kDeg, 70.0 * kDeg), 1.5 * kDeg, {0.0, 0.0, 4000.0});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t k = 0; k < m.rgb.size(); k += 3 * 97) m.rgb[k] = nan;
  m.cell(10, 70)[0] = std::numeric_limits<float>::infinity();
  const std::vector<SingleChannelRegion> r = findSingleChannelRegions(m);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].channel, 2);
  EXPECT_TRUE(std::isfinite(r[0].powerShare) && r[0].powerShare > 0.3 && r[0].powerShare <= 1.0);
}

TEST(ChannelCheck, NoProceduralMapIsSingleChannel) {
  for (std::string_view name : proceduralMapNames()) {
    const std::optional<PolarMap> m = proceduralMap(name);
    ASSERT_TRUE(m.has_value()) << name;
    const std::vector<SingleChannelRegion> r = findSingleChannelRegions(*m);
    EXPECT_TRUE(r.empty()) << name << ": " << (r.empty() ? "" : describeSingleChannelRegion(r[0]));
  }
}

TEST(ChannelCheck, TheMonitorReportsEachAppearanceOnceAndCountsTheFrames) {
  const PolarMap plain = sky();
  PolarMap hot = plain;
  addDisc(hot, sphericalToDirection(100.0 * kDeg, 50.0 * kDeg), 1.5 * kDeg, {0.0, 0.0, 4000.0});
  using Event = SingleChannelMonitor::Event;
  SingleChannelMonitor m;
  EXPECT_TRUE(m.describe().empty());
  EXPECT_EQ(m.update(plain), Event::None);
  EXPECT_EQ(m.update(hot), Event::Appeared);
  EXPECT_NE(m.describe().find("single-channel"), std::string::npos);
  EXPECT_EQ(m.update(hot), Event::None);  // still there: not again
  EXPECT_EQ(m.update(hot), Event::None);
  EXPECT_TRUE(m.active());
  EXPECT_EQ(m.update(plain), Event::Cleared);
  EXPECT_FALSE(m.active());
  EXPECT_EQ(m.update(plain), Event::None);
  EXPECT_EQ(m.update(hot), Event::Appeared);  // back: reported again
  EXPECT_EQ(m.framesSeen(), 4u);
  // A first map with a region is an appearance.
  SingleChannelMonitor first;
  EXPECT_EQ(first.update(hot), Event::Appeared);
  EXPECT_EQ(first.framesSeen(), 1u);
}

TEST(ChannelCheck, DetectionAllocatesNothingOnceSized) {
  const PolarMap plain = sky();
  PolarMap m = plain;
  addDisc(m, sphericalToDirection(100.0 * kDeg, 50.0 * kDeg), 1.5 * kDeg, {0.0, 0.0, 4000.0});
  SingleChannelDetector d;
  ASSERT_EQ(d.detect(m).size(), 1u);
  const std::size_t before = test::allocationCount.load();
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(d.detect(m).size(), 1u);
    EXPECT_TRUE(d.detect(plain).empty());
  }
  EXPECT_EQ(test::allocationCount.load(), before);
}

}  // namespace
}  // namespace ls
