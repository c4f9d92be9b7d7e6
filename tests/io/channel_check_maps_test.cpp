// Single-channel hot regions (ls/core/channel_check.h) on the bundled maps: none of the six has
// one (the park sun is repaired, data/README.md), each map's most single-channel hot region
// printed for the record (its margin to the rule); and the park map with its sun's red and green
// zeroed again, as the original file had them, is found: blue, in the sun's direction, about a
// third of the map's power.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "io/bundled_maps.h"
#include "ls/core/channel_check.h"
#include "ls/core/mapping.h"
#include "ls/io/image_io.h"

namespace ls {
namespace {

TEST(ChannelCheckOnBundledMaps, NoBundledMapHasASingleChannelHotRegion) {
  for (const std::string& name : test::kBundledMaps) {
    const PolarMap& map = test::bundledMap(name);
    ASSERT_GT(map.cellCount(), 0u) << name;
    const std::vector<SingleChannelRegion> found = findSingleChannelRegions(map);
    EXPECT_TRUE(found.empty()) << name << ": " << describeSingleChannelRegion(found.front());
    // For the record: every hot region of 1% or more, whatever its colour; the largest
    // one-channel share among them is the map's margin to the rule (0.95).
    SingleChannelOptions all;
    all.channelShare = 0.0;
    const std::vector<SingleChannelRegion> hot = findSingleChannelRegions(map, all);
    const auto most = std::max_element(hot.begin(), hot.end(), [](const auto& a, const auto& b) {
      return a.channelShare < b.channelShare;
    });
    if (most == hot.end()) {
      std::printf("%-9s no hot region of 1%% or more\n", name.c_str());
    } else {
      std::printf("%-9s %zu hot regions; most single-channel: %s %.3f of %.1f%% of the power\n",
                  name.c_str(), hot.size(), channelName(most->channel), most->channelShare,
                  100.0 * most->powerShare);
      EXPECT_LT(most->channelShare, SingleChannelOptions{}.channelShare) << name;
    }
  }
}

TEST(ChannelCheckOnBundledMaps, TheParkSunWithItsRedAndGreenLostIsFound) {
  Result<Image> img = readImage(std::filesystem::path(LS_DATA_DIR) / "hdri" / "park.exr");
  ASSERT_TRUE(img.ok()) << img.error();
  Image& im = img.value();
  // The sun: the brightest pixel; the original file had red = green = 0 over the 6 x 6 pixels
  // around it (the resampling kernel's footprint).
  int sx = 0, sy = 0;
  double best = -1.0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const float* p = im.pixel(x, y);
      const double s = static_cast<double>(p[0]) + p[1] + p[2];
      if (s > best) best = s, sx = x, sy = y;
    }
  for (int y = sy - 3; y < sy + 3; ++y)
    for (int x = sx - 3; x < sx + 3; ++x) im.pixel(x, y)[0] = im.pixel(x, y)[1] = 0.0f;
  sanitizeEnvironmentImage(im, kDefaultPolarWidth, kDefaultPolarHeight);
  const PolarMap map = polarFromEquirect(im);

  const std::vector<SingleChannelRegion> found = findSingleChannelRegions(map);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].channel, 2);
  EXPECT_GT(found[0].channelShare, 0.99);
  const glm::dvec3 sun = equirectToDirection({sx + 0.5, sy + 0.5}, im.width, im.height);
  const double d = found[0].direction.x * sun.x + found[0].direction.y * sun.y +
                   found[0].direction.z * sun.z;
  EXPECT_LT(std::acos(std::min(d, 1.0)), 1.5 * kPi / 180.0);  // within two pixels
  // Blue only, the sun's core still holds a third of the map's r + g + b power
  EXPECT_GT(found[0].powerShare, 0.3);
  std::printf("park, red and green of the sun zeroed: %s\n",
              describeSingleChannelRegion(found[0]).c_str());
}

}  // namespace
}  // namespace ls
