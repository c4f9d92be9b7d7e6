// The environment image (ls/wire/environment.h) of every bundled map: within the 16 KB bound at
// the largest resolution that fits, and decoded within the encoding's error bound of the
// resampled image (per channel max(r, g, b) / 511). Prints the sizes (docs/results.md's table).
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "io/bundled_maps.h"
#include "ls/wire/environment.h"

namespace ls {
namespace {

TEST(EnvironmentMaps, EveryBundledMapFitsAndDecodesWithinTheBound) {
  for (const std::string& name : test::kBundledMaps) {
    const PolarMap& map = test::bundledMap(name);
    ASSERT_FALSE(map.rgb.empty()) << name;
    wire::EnvironmentImageData meta;
    meta.streamId = name;
    Result<wire::EncodedEnvironment> e = wire::encodeEnvironment(map, meta);
    ASSERT_TRUE(e.ok()) << name << ": " << e.error();
    EXPECT_LE(e->message.size(), wire::kMaxEnvironmentMessageBytes) << name;
    Result<wire::EnvironmentImageData> d = wire::decodeEnvironment(
        {reinterpret_cast<const std::uint8_t*>(e->message.data()), e->message.size()});
    ASSERT_TRUE(d.ok()) << name << ": " << d.error();
    std::vector<float> want;
    wire::resampleHemisphere(map, e->width, e->height, want);
    ASSERT_EQ(d->rgb.size(), want.size());
    double worst = 0.0;
    for (std::size_t p = 0; p < want.size(); p += 3) {
      const double m = std::max({want[p], want[p + 1], want[p + 2]});
      for (int k = 0; k < 3; ++k) {
        const double err = std::abs(static_cast<double>(d->rgb[p + k]) - want[p + k]);
        EXPECT_LE(err, m / 511.0) << name << " pixel " << p / 3;
        if (m > 0.0) worst = std::max(worst, err / m);
      }
    }
    std::printf("%-10s %3dx%-3d %6zu bytes (data %6zu), worst error / pixel max %.2e\n",
                name.c_str(), e->width, e->height, e->message.size(), e->dataBytes, worst);
  }
}

}  // namespace
}  // namespace ls
