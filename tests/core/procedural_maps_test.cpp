// Procedural maps (procedural_maps.h): every named map exists, is finite and non-negative and
// deterministic; rectangles add exactly their solid angle times radiance; small discs keep
// their power.
#include <cmath>

#include <gtest/gtest.h>

#include "ls/core/animation.h"
#include "ls/core/mapping.h"
#include "ls/core/procedural_maps.h"

namespace ls {
namespace {

TEST(ProceduralMaps, EveryNameGivesAFiniteLitMap) {
  ASSERT_EQ(proceduralMapNames().size(), 6u);
  for (std::string_view name : proceduralMapNames()) {
    const std::optional<PolarMap> m = proceduralMap(name, 90, 30);
    ASSERT_TRUE(m.has_value()) << name;
    ASSERT_EQ(m->rgb.size(), 3u * 90u * 30u);
    for (float v : m->rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f) << name;
    EXPECT_GT(totalPower(*m).y, 0.0) << name;
    EXPECT_EQ(proceduralMap(name, 90, 30)->rgb, m->rgb) << name;  // deterministic
  }
  EXPECT_FALSE(proceduralMap("sunny", 90, 30).has_value());
  EXPECT_FALSE(proceduralMap("lamps", 0, 30).has_value());
}

TEST(ProceduralMaps, RectanglesAddTheirExactPower) {
  PolarMap m(360, 90);
  // 0.3 .. 0.71 rad in theta, wrapping across phi = 0 (6.0 .. 6.5 rad).
  addPolarRect(m, 0.3, 0.71, 6.0, 6.5, {2.0, 1.0, 0.5});
  const double omega = 0.5 * (std::cos(0.3) - std::cos(0.71));
  const glm::dvec3 p = totalPower(m);
  EXPECT_NEAR(p.x, 2.0 * omega, 1e-6 * p.x);
  EXPECT_NEAR(p.z, 0.5 * omega, 1e-6 * p.x);
  // A rectangle past the horizon is clipped to it; an empty one adds nothing.
  PolarMap h(36, 9);
  addPolarRect(h, 1.0, 2.0, 0.0, kTwoPi, {1.0, 1.0, 1.0});
  EXPECT_NEAR(totalPower(h).x, kTwoPi * std::cos(1.0), 1e-6);
  PolarMap e(36, 9);
  addPolarRect(e, 1.0, 1.0, 0.0, 1.0, {1.0, 1.0, 1.0});
  EXPECT_EQ(totalPower(e).x, 0.0);
}

TEST(ProceduralMaps, TheLowSunCarriesMostOfTheHorizonSkysPower) {
  // The sun of "horizon-sun" (a 0.6 degree disc at 2 degrees elevation) is smaller than a cell;
  // the disc keeps its power (9 rgb units in red; the sky under it adds a little).
  const PolarMap withSun = *proceduralMap("horizon-sun");
  PolarMap sky = withSun;
  const glm::dvec3 sunDir = sphericalToDirection(40.0 * kPi / 180.0, 88.0 * kPi / 180.0);
  double inDisc = 0.0;
  for (int i = 0; i < sky.height; ++i)
    for (int j = 0; j < sky.width; ++j) {
      const glm::dvec3 c = polarToDirection({j + 0.5, i + 0.5}, sky.width, sky.height);
      if (c.x * sunDir.x + c.y * sunDir.y + c.z * sunDir.z > std::cos(0.03))
        inDisc += sky.cell(j, i)[0] * polarCellSolidAngle(i, sky.width, sky.height);
    }
  EXPECT_GT(inDisc, 9.0);
  EXPECT_LT(inDisc, 9.1);
}

}  // namespace
}  // namespace ls
