#include "ls/core/procedural_maps.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include <glm/geometric.hpp>

#include "ls/core/animation.h"
#include "ls/core/mapping.h"

namespace ls {
namespace {

constexpr double kDeg = kPi / 180.0;

constexpr std::array<std::string_view, 6> kNames = {"horizon-sun", "softboxes", "window",
                                                    "high-sun",    "lamps",     "overcast"};

using Radiance = std::function<glm::dvec3(const glm::dvec3&)>;

// Each cell gets the solid-angle-weighted mean of f over 4 x 4 points.
void addSmooth(PolarMap& map, const Radiance& f) {
  constexpr int kSub = 4;
  for (int i = 0; i < map.height; ++i) {
    for (int j = 0; j < map.width; ++j) {
      glm::dvec3 sum(0.0);
      double weight = 0.0;
      for (int b = 0; b < kSub; ++b) {
        for (int a = 0; a < kSub; ++a) {
          const glm::dvec2 xy{j + (a + 0.5) / kSub, i + (b + 0.5) / kSub};
          const double w = polarJacobian(xy, map.width, map.height);
          sum += w * f(polarToDirection(xy, map.width, map.height));
          weight += w;
        }
      }
      float* px = map.cell(j, i);
      for (int c = 0; c < 3; ++c) px[c] += static_cast<float>(sum[c] / weight);
    }
  }
}

// A clear sky: brighter and warmer towards the horizon, with a glow around the sun.
Radiance clearSky(const glm::dvec3& sun, const glm::dvec3& zenith, double glow) {
  return [sun, zenith, glow](const glm::dvec3& w) {
    const double horizon = 1.0 + 2.0 * std::pow(1.0 - std::max(w.z, 0.0), 4.0);
    const double c = std::clamp(glm::dot(w, sun), -1.0, 1.0);
    const double halo = glow * std::exp(6.0 * (c - 1.0)) + 3.0 * glow * std::exp(60.0 * (c - 1.0));
    const glm::dvec3 warm(1.0, 0.85, 0.7);
    return zenith * horizon + warm * (halo * zenith.z);
  };
}

// A disc of radius r whose power (integral of L) is exactly `power` per channel: the
// supersampled disc's own power is measured and scaled to it (a disc under a cell would
// otherwise be off by its supersampling, a few percent).
void addSource(PolarMap& map, double phi, double elevationDeg, double radiusDeg,
               const glm::dvec3& power) {
  PolarMap disc(map.width, map.height);
  addDisc(disc, sphericalToDirection(phi * kDeg, (90.0 - elevationDeg) * kDeg), radiusDeg * kDeg,
          glm::dvec3(1.0));
  const double unit = totalPower(disc).x;
  if (!(unit > 0.0)) return;
  // The disc's place inside each cell (its mean directions) blends into the map's by luminance.
  ensureMeanDirections(map);
  for (std::size_t k = 0; k < disc.rgb.size(); k += 3) {
    if (disc.rgb[k] == 0.0f) continue;
    float* px = map.rgb.data() + k;
    const double oldY = std::max(luminance(px[0], px[1], px[2]), 0.0);
    for (std::size_t c = 0; c < 3; ++c) {
      px[c] += static_cast<float>(disc.rgb[k] / unit * power[static_cast<int>(c)]);
    }
    const double addY =
        std::max(disc.rgb[k] / unit * luminance(power.x, power.y, power.z), 0.0);
    if (!(oldY + addY > 0.0)) continue;
    float* m = map.meanDirection.data() + k;
    const float* d = disc.meanDirection.data() + k;
    for (std::size_t c = 0; c < 3; ++c) {
      m[c] = static_cast<float>((oldY * m[c] + addY * d[c]) / (oldY + addY));
    }
  }
}

PolarMap horizonSun(int w, int h) {
  PolarMap m(w, h);
  const glm::dvec3 sun = sphericalToDirection(40.0 * kDeg, 88.0 * kDeg);
  addSmooth(m, clearSky(sun, {0.35, 0.5, 0.9}, 2.0));
  addSource(m, 40.0, 2.0, 0.6, {9.0, 5.5, 2.5});  // a low, reddened sun
  return m;
}

PolarMap highSun(int w, int h) {
  PolarMap m(w, h);
  const glm::dvec3 sun = sphericalToDirection(200.0 * kDeg, 35.0 * kDeg);
  addSmooth(m, clearSky(sun, {0.3, 0.45, 1.0}, 1.0));
  addSource(m, 200.0, 55.0, 0.5, {30.0, 29.0, 27.0});
  return m;
}

PolarMap overcast(int w, int h) {
  PolarMap m(w, h);
  // The CIE overcast sky: L(theta) = L_z (1 + 2 cos theta) / 3, a little darker on one side.
  addSmooth(m, [](const glm::dvec3& d) {
    const double l = (1.0 + 2.0 * std::max(d.z, 0.0)) / 3.0 * (1.0 + 0.15 * d.x);
    return glm::dvec3(0.95, 1.0, 1.05) * l;
  });
  return m;
}

PolarMap softboxes(int w, int h) {
  PolarMap m(w, h);
  addSmooth(m, [](const glm::dvec3& d) { return glm::dvec3(0.02 + 0.01 * d.z); });
  // Four small softboxes (key, fill, two rims) and a strip light overhead.
  addPolarRect(m, 40.0 * kDeg, 48.0 * kDeg, 30.0 * kDeg, 38.0 * kDeg, {400.0, 390.0, 380.0});
  addPolarRect(m, 55.0 * kDeg, 65.0 * kDeg, 140.0 * kDeg, 150.0 * kDeg, {90.0, 90.0, 95.0});
  addPolarRect(m, 70.0 * kDeg, 74.0 * kDeg, 215.0 * kDeg, 218.0 * kDeg, {900.0, 880.0, 860.0});
  addPolarRect(m, 70.0 * kDeg, 74.0 * kDeg, 300.0 * kDeg, 303.0 * kDeg, {700.0, 700.0, 720.0});
  addPolarRect(m, 8.0 * kDeg, 11.0 * kDeg, 330.0 * kDeg, 390.0 * kDeg, {60.0, 60.0, 60.0});
  return m;
}

PolarMap window(int w, int h) {
  PolarMap m(w, h);
  // Walls and ceiling lit by the window, brighter on its side; a ceiling lamp.
  addSmooth(m, [](const glm::dvec3& d) {
    const double side = 0.5 + 0.5 * d.y;
    return glm::dvec3(0.25, 0.22, 0.2) * (0.3 + side);
  });
  addPolarRect(m, 55.0 * kDeg, 88.0 * kDeg, 70.0 * kDeg, 110.0 * kDeg, {12.0, 14.0, 18.0});
  addSource(m, 90.0, 20.0, 0.5, {3.0, 2.9, 2.7});  // the sun seen through the window
  addSource(m, 0.0, 85.0, 3.0, {0.8, 0.7, 0.5});
  return m;
}

PolarMap lamps(int w, int h) {
  PolarMap m(w, h);
  addSmooth(m, [](const glm::dvec3& d) {
    return glm::dvec3(0.002, 0.003, 0.008) * (1.0 + 3.0 * std::pow(1.0 - std::max(d.z, 0.0), 3.0));
  });
  // Twelve street lamps: sodium and white, at different distances.
  for (int k = 0; k < 12; ++k) {
    const double phi = 17.0 + 29.0 * k + 7.0 * std::sin(1.7 * k);
    const double elevation = 4.0 + 21.0 * std::fmod(0.618034 * (k + 1), 1.0);
    const double p = 0.02 * (1.0 + 3.0 * std::fmod(0.414214 * (k + 3), 1.0));
    const glm::dvec3 colour =
        (k % 3 == 0) ? glm::dvec3(0.9, 0.95, 1.0) : glm::dvec3(1.0, 0.55, 0.15);
    addSource(m, phi, elevation, 0.4 + 0.3 * (k % 2), colour * p);
  }
  return m;
}

}  // namespace

std::span<const std::string_view> proceduralMapNames() { return kNames; }

std::optional<PolarMap> proceduralMap(std::string_view name, int width, int height) {
  if (width < 1 || height < 1) return std::nullopt;
  if (name == "horizon-sun") return horizonSun(width, height);
  if (name == "softboxes") return softboxes(width, height);
  if (name == "window") return window(width, height);
  if (name == "high-sun") return highSun(width, height);
  if (name == "lamps") return lamps(width, height);
  if (name == "overcast") return overcast(width, height);
  return std::nullopt;
}

void addPolarRect(PolarMap& map, double theta0, double theta1, double phi0, double phi1,
                  const glm::dvec3& rgb) {
  if (!(theta1 > theta0) || !(phi1 > phi0)) return;
  const double dt = kHalfPi / map.height, dp = kTwoPi / map.width;
  theta0 = std::clamp(theta0, 0.0, kHalfPi);
  theta1 = std::clamp(theta1, 0.0, kHalfPi);
  phi1 = std::min(phi1, phi0 + kTwoPi);
  for (int i = 0; i < map.height; ++i) {
    const double a = std::max(theta0, i * dt), b = std::min(theta1, (i + 1) * dt);
    if (b <= a) continue;
    // Covered fraction of the row's cos-theta range (the solid angle is linear in cos theta).
    const double ft = (std::cos(a) - std::cos(b)) / (std::cos(i * dt) - std::cos((i + 1) * dt));
    for (int j = 0; j < map.width; ++j) {
      double covered = 0.0;
      // The rectangle's azimuths may wrap: test the cell at j and at j + W.
      for (int wrap = 0; wrap < 2; ++wrap) {
        const double p = (j + wrap * map.width) * dp, q = p + dp;
        covered += std::max(0.0, std::min(phi1, q) - std::max(phi0, p));
      }
      if (covered <= 0.0) continue;
      const double f = ft * covered / dp;
      float* px = map.cell(j, i);
      for (int c = 0; c < 3; ++c) px[c] += static_cast<float>(f * rgb[c]);
    }
  }
}

}  // namespace ls
