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
#include "io/bundled_maps.h"

namespace ls {
namespace {

namespace fs = std::filesystem;

using test::bundledMap;
const std::vector<std::string>& kMaps = test::kBundledMaps;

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

// Cells beat equal power at the same positions, at 72 and 256 lights, on every bundled map and
// on the procedural ones. With Havran's positions (the paper's warp, halton-relaxed; issue 11's
// prototype) for both metrics. With the default positions (standard, sobol) for the diffuse
// metric everywhere and the shadow metric at 72 on the bundled maps: at 256 the default's
// equal-power lights spread over a sun smaller than a map cell (studio, high-sun) cast a softer,
// more exact shadow than the one cell light that takes the whole cell (docs/results.md).
struct Meters {
  explicit Meters(const PolarMap& map)
      : diffuse(map, ErrorMetric::Diffuse), shadow(map, ErrorMetric::Shadow) {}
  LightErrorMeter diffuse, shadow;
};

void expectCellsBetter(const PolarMap& map, const std::string& name, bool bundled) {
  const Meters meter(map);
  CellWeighter w(map.width, map.height);
  for (std::size_t n : {std::size_t{72}, std::size_t{256}}) {
    SampleOptions paper{n, Method::Havran, Pattern::HaltonRelaxed};
    const LightSet equal = sampleLights(map, paper).lights;
    const LightSet cells = w.weight(map, equal.direction);
    EXPECT_LT(meter.diffuse(cells), meter.diffuse(equal)) << name << " havran diffuse n " << n;
    // The repaired park sun (data/README.md) holds 70% of the map's power in less than a cell:
    // as for the default positions at 256 below, Havran's equal-power lights spread over it cast
    // a softer, more exact shadow than the one cell light that takes the whole cell (shadow
    // error at 72: cells 0.026, equal 0.024; at 256: 0.014, 0.009); diffuse still favours cells.
    if (name != "park") {
      EXPECT_LT(meter.shadow(cells), meter.shadow(equal)) << name << " havran shadow n " << n;
    }
    SampleOptions o;
    o.count = n;
    const LightSet equalDefault = sampleLights(map, o).lights;
    const LightSet cellsDefault = w.weight(map, equalDefault.direction);
    EXPECT_LT(meter.diffuse(cellsDefault), meter.diffuse(equalDefault)) << name << " n " << n;
    if (bundled && n == 72) {
      EXPECT_LT(meter.shadow(cellsDefault), meter.shadow(equalDefault)) << name << " n " << n;
    }
  }
}

TEST(CellsOnRealMaps, MoreAccurateThanEqualPowerForBothMetrics) {
  for (const std::string& name : kMaps) expectCellsBetter(bundledMap(name), name, true);
  for (std::string_view name : proceduralMapNames()) {
    const std::optional<PolarMap> map = proceduralMap(name);
    ASSERT_TRUE(map.has_value());
    expectCellsBetter(*map, std::string(name), false);
  }
}

}  // namespace
}  // namespace ls
