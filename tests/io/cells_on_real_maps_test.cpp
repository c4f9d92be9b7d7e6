// Cell-integrated lights (cell_weights.h) on the bundled real maps (data/hdri/*.exr, loaded by
// ls_io): power conserved exactly at every light count, and more accurate than the equal-power
// lights at the same positions for both error metrics (reference.h quadrature), issue 11.
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ls/core/cell_weights.h"
#include "ls/core/light_count.h"
#include "ls/core/lights.h"
#include "ls/core/polar_map.h"
#include "ls/core/procedural_maps.h"
#include "ls/io/image_io.h"

namespace ls {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kMaps = {"apartment", "forest", "night", "park", "studio", "sunset"};

const PolarMap& bundledMap(const std::string& name) {
  static std::map<std::string, PolarMap> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    const Result<LoadedMap> m = loadEnvironmentMap(fs::path(LS_DATA_DIR) / "hdri" / (name + ".exr"));
    EXPECT_TRUE(m.ok()) << (m.ok() ? "" : m.error());
    it = cache.emplace(name, m.ok() ? m.value().map : PolarMap()).first;
  }
  return it->second;
}

TEST(CellsOnRealMaps, PowerIsConservedAtEveryCount) {
  for (const std::string& name : kMaps) {
    const PolarMap& map = bundledMap(name);
    ASSERT_EQ(map.width, kDefaultPolarWidth) << name;
    const glm::dvec3 total = totalPower(map);
    SampleOptions o;
    o.count = 1944;
    const std::vector<glm::vec3> dirs = sampleLights(map, o).lights.direction;
    CellWeighter w(map.width, map.height);
    LightSet lights;
    for (std::size_t n : {std::size_t{1}, std::size_t{16}, std::size_t{72}, std::size_t{256},
                          std::size_t{1944}}) {
      w.weight(map, std::span(dirs).first(n), lights);
      glm::dvec3 sum(0.0);
      for (const glm::dvec3& p : w.power()) sum += p;
      const glm::dvec3 floatSum = lights.totalRgb();
      for (int c = 0; c < 3; ++c) {
        EXPECT_LE(std::abs(sum[c] - total[c]), 1e-9 * total[c]) << name << " n " << n;
        EXPECT_LE(std::abs(floatSum[c] - total[c]), 1e-6 * total[c]) << name << " n " << n;
      }
    }
  }
}

// Cells beat equal power at the same positions, on every bundled map and on the procedural ones,
// for both metrics, at 72 and 256 lights; the equal lights are the default sample output.
void expectCellsBetter(const PolarMap& map, const std::string& name) {
  const LightErrorMeter diffuse(map, ErrorMetric::Diffuse);
  const LightErrorMeter shadow(map, ErrorMetric::Shadow);
  CellWeighter w(map.width, map.height);
  for (std::size_t n : {std::size_t{72}, std::size_t{256}}) {
    SampleOptions o;
    o.count = n;
    const LightSet equal = sampleLights(map, o).lights;
    const LightSet cells = w.weight(map, equal.direction);
    EXPECT_LT(diffuse(cells), diffuse(equal)) << name << " diffuse n " << n;
    EXPECT_LT(shadow(cells), shadow(equal)) << name << " shadow n " << n;
  }
}

TEST(CellsOnRealMaps, MoreAccurateThanEqualPowerForBothMetrics) {
  for (const std::string& name : kMaps) expectCellsBetter(bundledMap(name), name);
  for (std::string_view name : proceduralMapNames()) {
    const std::optional<PolarMap> map = proceduralMap(name);
    ASSERT_TRUE(map.has_value());
    expectCellsBetter(*map, std::string(name));
  }
}

}  // namespace
}  // namespace ls
