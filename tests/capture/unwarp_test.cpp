#include "ls/capture/unwarp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <optional>
#include <random>
#include <set>
#include <vector>

#include "ls/core/mapping.h"

namespace ls::capture {
namespace {

constexpr double kDeg = kPi / 180.0;

/// An equidistant lens whose circle (radius n/2 - 1) lies on an n x n sensor.
FisheyeLens equidistantLens(int n, double fovDeg) {
  return FisheyeLens::equidistant(n, n, 0.5 * n, 0.5 * n, 0.5 * n - 1.0, fovDeg);
}

/// A Kannala-Brandt lens with mild distortion, tilted 20 degrees about the camera x axis.
FisheyeLens distortedTiltedLens(int n) {
  FisheyeLens lens = equidistantLens(n, 190.0);
  lens.k = {0.02, -0.004, 0.0005, 0.0};
  // Keep the rim where it was: fx = radius / theta_d(maxTheta).
  const double radius = 0.5 * n - 1.0;
  lens.fx = lens.fy = radius / lens.distortTheta(lens.maxThetaRad);
  lens.cameraToWorld = glm::dmat3(glm::rotate(glm::dmat4(1.0), 20.0 * kDeg, glm::dvec3(1, 0, 0)));
  return lens;
}

/// Solid angle per unit pixel area at q, by central differences of the lens (independent of the
/// table's spherical quadrilaterals).
double densityAt(const FisheyeLens& lens, const glm::dvec2& q) {
  const double h = 1e-3;
  const auto px = lens.unproject(q + glm::dvec2(h, 0));
  const auto mx = lens.unproject(q - glm::dvec2(h, 0));
  const auto py = lens.unproject(q + glm::dvec2(0, h));
  const auto my = lens.unproject(q - glm::dvec2(0, h));
  if (!px || !mx || !py || !my) return 0.0;
  return glm::length(glm::cross((*px - *mx) / (2 * h), (*py - *my) / (2 * h)));
}

/// An image of the lens's size: pixel = L(direction of its centre), 0 outside the circle.
Image renderField(const FisheyeLens& lens, const std::function<glm::dvec3(const glm::dvec3&)>& L,
                  float outside = 0.0f) {
  Image img{lens.width, lens.height,
            std::vector<float>(3 * static_cast<std::size_t>(lens.width) * lens.height, outside)};
  for (int y = 0; y < lens.height; ++y) {
    for (int x = 0; x < lens.width; ++x) {
      const auto d = lens.unproject({x + 0.5, y + 0.5});
      if (!d) continue;
      const glm::dvec3 v = L(*d);
      float* p = img.pixel(x, y);
      for (int c = 0; c < 3; ++c) p[c] = static_cast<float>(v[c]);
    }
  }
  return img;
}

/// Sum over covered cells of polarCellSolidAngle.
double coveredSolidAngle(const Unwarper& u) {
  double sum = 0.0;
  for (int i = 0; i < u.polarHeight(); ++i) {
    for (int j = 0; j < u.polarWidth(); ++j) {
      if (u.cellMask()[static_cast<std::size_t>(i) * u.polarWidth() + j]) {
        sum += polarCellSolidAngle(i, u.polarWidth(), u.polarHeight());
      }
    }
  }
  return sum;
}

bool allFinite(const PolarMap& m) {
  return std::all_of(m.rgb.begin(), m.rgb.end(), [](float v) { return std::isfinite(v); });
}

double circleSolidAngle(double maxTheta) { return kTwoPi * (1.0 - std::cos(maxTheta)); }

TEST(Unwarp, SolidAnglesSumToTheImageCircle) {
  for (const FisheyeLens& lens :
       {equidistantLens(384, 180.0), equidistantLens(300, 160.0), distortedTiltedLens(320)}) {
    const Unwarper u(lens);
    ASSERT_TRUE(u.lensStatus().ok()) << u.lensStatus().error();
    const double expected = circleSolidAngle(lens.maxThetaRad);
    EXPECT_NEAR(u.sampledSolidAngle() / expected, 1.0, 1e-4)
        << "fov " << 2 * lens.maxThetaRad / kDeg;
    // What the cells hold is what the pixels gave.
    double cells = 0.0, pixels = 0.0;
    for (float w : u.cellWeights()) cells += w;
    for (float w : u.pixelSolidAngles()) pixels += w;
    EXPECT_NEAR(cells / pixels, 1.0, 1e-6);
    EXPECT_GT(u.splitPixels(), 0u);
  }
}

TEST(Unwarp, CellWeightsApproachCellSolidAngles) {
  // 180 degrees: every cell is covered; its weight sum is its solid angle up to the sub-pixel
  // discretisation of its edges (measured: rms 1.3 %, max 6 % for cells of 10-32 px^2 with
  // 4 x 4 samples; twice as good with 8 x 8).
  const Unwarper u(equidistantLens(1024, 180.0));
  EXPECT_EQ(u.maskedCells(), 0u);
  double total = 0.0;
  for (int i = 0; i < u.polarHeight(); ++i) {
    for (int j = 0; j < u.polarWidth(); ++j) {
      const double w = u.cellWeights()[static_cast<std::size_t>(i) * u.polarWidth() + j];
      total += w;
      if (i >= 18) {
        EXPECT_NEAR(w / polarCellSolidAngle(i, u.polarWidth(), u.polarHeight()), 1.0, 0.08)
            << "cell " << j << "," << i;
      }
    }
  }
  EXPECT_NEAR(total / kTwoPi, 1.0, 1e-4);
}

TEST(Unwarp, ConstantRadianceGivesConstantMap) {
  for (const FisheyeLens& lens : {equidistantLens(384, 180.0), distortedTiltedLens(320)}) {
    for (double scale : {1e-8, 1.0, 1e8}) {
      const glm::dvec3 L = scale * glm::dvec3(1.0, 2.5, 0.25);
      const Unwarper u(lens);
      const PolarMap m = u.unwarp(renderField(lens, [&](const glm::dvec3&) { return L; }));
      ASSERT_TRUE(allFinite(m));
      for (std::size_t c = 0; c < m.cellCount(); ++c) {
        for (int k = 0; k < 3; ++k) {
          const float v = m.rgb[3 * c + static_cast<std::size_t>(k)];
          if (u.cellMask()[c]) {
            ASSERT_NEAR(v / L[k], 1.0, 1e-5) << "cell " << c;
          } else {
            ASSERT_EQ(v, 0.0f);
          }
        }
      }
      const glm::dvec3 power = totalPower(m);
      const double covered = coveredSolidAngle(u);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(power[k] / (L[k] * covered), 1.0, 1e-3);
    }
  }
  // Without tilt the 180-degree lens covers the whole hemisphere.
  const Unwarper u(equidistantLens(384, 180.0));
  EXPECT_NEAR(coveredSolidAngle(u) / kTwoPi, 1.0, 1e-12);
  // The tilted camera misses part of the hemisphere: those cells are masked, not black holes.
  const Unwarper tilted(distortedTiltedLens(320));
  EXPECT_GT(tilted.maskedCells(), 0u);
}

TEST(Unwarp, AnyPolarSizeAndSubsampling) {
  // From one cell for the whole hemisphere to cells far smaller than a pixel; 1 to 8 samples.
  const FisheyeLens lens = equidistantLens(256, 180.0);
  const Image img = renderField(lens, [](const glm::dvec3&) { return glm::dvec3(0.5, 4.0, 2.0); });
  for (const UnwarpOptions o : {UnwarpOptions{1, 1, 4}, UnwarpOptions{7, 3, 1},
                                UnwarpOptions{360, 90, 1}, UnwarpOptions{1440, 360, 8}}) {
    const Unwarper u(lens, o);
    EXPECT_EQ(u.maskedCells(), 0u);
    // The rim's midpoint rule counts whole pixels: the lattice error of a 127 px circle is
    // ~4e-4 here (it falls as R^(-4/3)).
    EXPECT_NEAR(u.sampledSolidAngle() / kTwoPi, 1.0, 1e-3);
    double weights = 0.0;
    for (float w : u.cellWeights()) weights += w;
    EXPECT_NEAR(weights / u.sampledSolidAngle(), 1.0, 1e-6);
    const PolarMap m = u.unwarp(img);
    ASSERT_EQ(m.width, o.polarWidth);
    ASSERT_EQ(m.height, o.polarHeight);
    for (std::size_t c = 0; c < m.cellCount(); ++c) {
      ASSERT_NEAR(m.rgb[3 * c + 1], 4.0f, 4e-5f)
          << o.polarWidth << "x" << o.polarHeight << " cell " << c;
    }
    EXPECT_NEAR(totalPower(m).z / (2.0 * kTwoPi), 1.0, 1e-5);
  }
}

TEST(Unwarp, CircleCroppedBySensor) {
  // A full-frame fisheye: the circle (radius 200 px) is wider than the 320 x 240 sensor. Only
  // cells whose centre lands on the sensor are covered; they are still exact means.
  const FisheyeLens lens = FisheyeLens::equidistant(320, 240, 160.0, 120.0, 200.0, 180.0);
  const Unwarper u(lens);
  EXPECT_GT(u.maskedCells(), 0u);
  EXPECT_LT(u.sampledSolidAngle(), 0.9 * kTwoPi);
  double pixels = 0.0;
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) pixels += densityAt(lens, {x + 0.5, y + 0.5});
  }
  EXPECT_NEAR(u.sampledSolidAngle() / pixels, 1.0, 1e-4);
  const PolarMap m = u.unwarp(renderField(lens, [](const glm::dvec3&) { return glm::dvec3(7.0); }));
  for (std::size_t c = 0; c < m.cellCount(); ++c) {
    ASSERT_NEAR(m.rgb[3 * c], u.cellMask()[c] ? 7.0f : 0.0f, 1e-5f) << "cell " << c;
  }
  // The zenith is on the sensor; the horizon at phi = 0 (image right, x = 360 px) is not.
  EXPECT_EQ(u.cellMask()[0], 1);
  EXPECT_EQ(u.cellMask()[89 * 360], 0);
}

TEST(Unwarp, PowerPreservedForSmoothField) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coef(-0.3, 0.3);
  for (const FisheyeLens& lens : {equidistantLens(512, 180.0), distortedTiltedLens(384)}) {
    // A random smooth positive field: low-order terms in the direction's coordinates.
    const glm::dvec3 a(coef(rng), coef(rng), coef(rng));
    const glm::dvec3 b(coef(rng), coef(rng), coef(rng));
    const double f = 2.0 + 3.0 * std::abs(coef(rng));
    const auto L = [&](const glm::dvec3& d) {
      const double s = 1.0 + a.x * d.x + a.y * d.y + a.z * d.z + b.x * std::sin(f * d.x) * d.y +
                       b.y * std::cos(f * d.y) + b.z * d.z * d.z;
      return glm::dvec3(s, 0.5 * s + 0.2 * d.z, 2.0 * s * (1.2 + 0.1 * d.x));
    };
    const Unwarper u(lens);
    const Image img = renderField(lens, L);
    const PolarMap m = u.unwarp(img);
    // Reference: sum of pixel L x pixel solid angle (finite differences) over pixels whose
    // centre sees the upper hemisphere.
    glm::dvec3 expected(0.0);
    for (int y = 0; y < lens.height; ++y) {
      for (int x = 0; x < lens.width; ++x) {
        const auto d = lens.unproject({x + 0.5, y + 0.5});
        if (!d || d->z < 0.0) continue;
        const double omega = densityAt(lens, {x + 0.5, y + 0.5});
        for (int k = 0; k < 3; ++k) expected[k] += img.pixel(x, y)[k] * omega;
      }
    }
    // The tilted lens misses part of the hemisphere: compare over what it covers only, using
    // the hemisphere integral of the covered cells' field.
    const glm::dvec3 power = totalPower(m);
    if (u.maskedCells() == 0) {
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(power[k] / expected[k], 1.0, 1e-3) << "channel " << k;
    } else {
      // Sum over covered cells of L(cell centre) x cell solid angle: the same field seen there.
      glm::dvec3 coveredField(0.0);
      for (int i = 0; i < m.height; ++i) {
        for (int j = 0; j < m.width; ++j) {
          if (!u.cellMask()[static_cast<std::size_t>(i) * m.width + j]) continue;
          coveredField += L(polarToDirection({j + 0.5, i + 0.5}, m.width, m.height)) *
                          polarCellSolidAngle(i, m.width, m.height);
        }
      }
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(power[k] / coveredField[k], 1.0, 2e-3) << "channel " << k;
    }
  }
}

/// The set of cells a pixel's footprint touches, by dense sampling of the pixel.
std::set<std::size_t> footprintCells(const FisheyeLens& lens, int x, int y, int w, int h) {
  std::set<std::size_t> cells;
  const int n = 64;
  for (int v = 0; v <= n; ++v) {
    for (int s = 0; s <= n; ++s) {
      const auto d =
          lens.unproject({x + static_cast<double>(s) / n, y + static_cast<double>(v) / n});
      if (!d || d->z < 0.0) continue;
      const Cell c = directionToPolarCell(*d, w, h);
      cells.insert(static_cast<std::size_t>(c.i) * w + c.j);
    }
  }
  return cells;
}

TEST(Unwarp, HotPixelPowerStaysInItsFootprint) {
  const FisheyeLens lens = equidistantLens(512, 180.0);
  const Unwarper u(lens);
  const std::vector<float> pixelOmega = u.pixelSolidAngles();
  // Pixels at several radii and azimuths, some inside one cell, some on cell edges; away from
  // the zenith, where empty cells take bilinear samples of neighbouring pixels.
  for (const glm::ivec2 p : {glm::ivec2(400, 256), glm::ivec2(300, 310), glm::ivec2(256, 100),
                             glm::ivec2(100, 420), glm::ivec2(260, 500), glm::ivec2(330, 256)}) {
    Image img{512, 512, std::vector<float>(3 * 512 * 512, 0.0f)};
    const float L = 1e6f;
    std::fill_n(img.pixel(p.x, p.y), 3, L);
    const PolarMap m = u.unwarp(img);
    const std::set<std::size_t> allowed = footprintCells(lens, p.x, p.y, m.width, m.height);
    double power = 0.0, exact = 0.0;
    int lit = 0;
    for (std::size_t c = 0; c < m.cellCount(); ++c) {
      const float v = m.rgb[3 * c];
      if (v == 0.0f) continue;
      ++lit;
      EXPECT_TRUE(allowed.count(c)) << "pixel " << p.x << "," << p.y << " lit cell " << c;
      power += v * polarCellSolidAngle(static_cast<int>(c) / m.width, m.width, m.height);
      exact += static_cast<double>(v) * u.cellWeights()[c];
    }
    EXPECT_GE(lit, 1);
    const double omega = densityAt(lens, {p.x + 0.5, p.y + 0.5});
    EXPECT_NEAR(pixelOmega[static_cast<std::size_t>(p.y) * 512 + p.x] / omega, 1.0, 1e-3);
    // Exactly: sum over cells of mean x weight sum = L x the pixel's solid angle.
    EXPECT_NEAR(exact / (L * omega), 1.0, 1e-3) << "pixel " << p.x << "," << p.y;
    // Over the cells' solid angles: the same up to each cell's weight sum / solid angle (the
    // sub-pixel discretisation of cells of 1-8 px^2 here).
    EXPECT_NEAR(power / (L * omega), 1.0, 0.15) << "pixel " << p.x << "," << p.y;
  }
}

/// A disc source of angular radius alpha around dir, rendered by 16 x 16 supersampling.
Image renderSun(const FisheyeLens& lens, const glm::dvec3& dir, double alpha, float L) {
  Image img{lens.width, lens.height,
            std::vector<float>(3 * static_cast<std::size_t>(lens.width) * lens.height, 0.0f)};
  const auto centre = lens.project(dir);
  const double cosAlpha = std::cos(alpha);
  const int reach = 40;
  const int n = 16;
  for (int y = static_cast<int>(centre->y) - reach; y <= static_cast<int>(centre->y) + reach; ++y) {
    for (int x = static_cast<int>(centre->x) - reach; x <= static_cast<int>(centre->x) + reach;
         ++x) {
      int inside = 0;
      for (int v = 0; v < n; ++v) {
        for (int s = 0; s < n; ++s) {
          const auto d = lens.unproject({x + (s + 0.5) / n, y + (v + 0.5) / n});
          if (d && glm::dot(*d, dir) >= cosAlpha) ++inside;
        }
      }
      std::fill_n(img.pixel(x, y), 3, L * static_cast<float>(inside) / (n * n));
    }
  }
  return img;
}

TEST(Unwarp, SunPowerAndDirectionAreRecovered) {
  const FisheyeLens lens = equidistantLens(1024, 180.0);  // 1 px = 0.176 degrees
  for (const UnwarpOptions options : {UnwarpOptions{}, UnwarpOptions{720, 180, 4}}) {
    const Unwarper u(lens, options);
    for (const auto& [theta, phi] :
         {std::pair{40.0, 70.0}, std::pair{72.5, 200.3}, std::pair{8.0, 315.0}}) {
      const glm::dvec3 dir = sphericalToDirection(phi * kDeg, theta * kDeg);
      const double alpha = 0.5 * kDeg;  // ~6 px wide
      const float L = 5e4f;
      const PolarMap m = u.unwarp(renderSun(lens, dir, alpha, L));
      double power = 0.0;
      glm::dvec3 centroid(0.0);
      for (int i = 0; i < m.height; ++i) {
        for (int j = 0; j < m.width; ++j) {
          const double p = m.cell(j, i)[1] * polarCellSolidAngle(i, m.width, m.height);
          power += p;
          centroid += p * polarToDirection({j + 0.5, i + 0.5}, m.width, m.height);
        }
      }
      const double expected = L * circleSolidAngle(alpha);
      EXPECT_NEAR(power / expected, 1.0, 0.02) << "theta " << theta << " cells " << m.width;
      const double errorDeg =
          std::acos(std::min(1.0, glm::dot(glm::normalize(centroid), dir))) / kDeg;
      EXPECT_LT(errorDeg, 0.5) << "theta " << theta << " cells " << m.width;
    }
  }
}

TEST(Unwarp, CellsBeyondMaxThetaAreMasked) {
  const FisheyeLens lens = equidistantLens(400, 160.0);  // maxTheta = 80 degrees = row 80
  const Unwarper u(lens);
  EXPECT_EQ(u.maskedCells(), 360u * 10u);
  for (int i = 0; i < 90; ++i) {
    for (int j = 0; j < 360; ++j) {
      EXPECT_EQ(u.cellMask()[static_cast<std::size_t>(i) * 360 + j], i < 80 ? 1 : 0);
    }
  }
  // Bright pixels outside the circle never leak in; masked cells are 0.
  const PolarMap m = u.unwarp(renderField(
      lens, [](const glm::dvec3&) { return glm::dvec3(3.0); }, 1e9f));
  for (int i = 80; i < 90; ++i) {
    for (int j = 0; j < 360; ++j) ASSERT_EQ(m.cell(j, i)[0], 0.0f);
  }
  EXPECT_NEAR(totalPower(m).x / (3.0 * circleSolidAngle(80.0 * kDeg)), 1.0, 1e-3);
  EXPECT_NEAR(u.sampledSolidAngle() / circleSolidAngle(80.0 * kDeg), 1.0, 1e-4);
}

TEST(Unwarp, EmptyCellsNearTheZenithAreFilled) {
  // At 256 px the first rows' cells are far smaller than a pixel: some get no sample and take
  // the bilinear sample at their centre, so a smooth field has no black covered cell.
  const FisheyeLens lens = equidistantLens(256, 180.0);
  const Unwarper u(lens);
  EXPECT_GT(u.filledCells(), 0u);
  const auto L = [](const glm::dvec3& d) { return glm::dvec3(1.0 + d.x, 2.0 + d.y, 1.5); };
  const PolarMap m = u.unwarp(renderField(lens, L));
  for (int i = 0; i < m.height; ++i) {
    for (int j = 0; j < m.width; ++j) {
      const glm::dvec3 want = L(polarToDirection({j + 0.5, i + 0.5}, m.width, m.height));
      for (int k = 0; k < 3; ++k) ASSERT_NEAR(m.cell(j, i)[k], want[k], 0.05) << j << "," << i;
    }
  }
}

/// A frame of random codes of the given format.
RawFrame randomFrame(int w, int h, PixelFormat f, int bits, std::uint32_t seed) {
  RawFrame frame;
  frame.width = w;
  frame.height = h;
  frame.format = f;
  frame.bitDepth = f == PixelFormat::RgbFloat ? 32 : bits;
  frame.data.resize(static_cast<std::size_t>(w) * h * static_cast<std::size_t>(bytesPerPixel(f)));
  std::mt19937 rng(seed);
  const std::size_t values =
      static_cast<std::size_t>(w) * h * static_cast<std::size_t>(channelCount(f));
  for (std::size_t i = 0; i < values; ++i) {
    const std::uint32_t code =
        static_cast<std::uint32_t>(rng()) & ((1u << std::min(bits, 16)) - 1u);
    if (f == PixelFormat::RgbFloat) {
      const float v =
          static_cast<float>(std::exp(std::uniform_real_distribution<double>(-8, 8)(rng)));
      std::memcpy(frame.data.data() + 4 * i, &v, 4);
    } else if (bytesPerPixel(f) / channelCount(f) == 2) {
      const auto c16 = static_cast<std::uint16_t>(code);
      std::memcpy(frame.data.data() + 2 * i, &c16, 2);
    } else {
      frame.data[i] = static_cast<std::uint8_t>(code);
    }
  }
  return frame;
}

/// The frame's radiance computed here from the LUT (mono -> grey).
Image radianceOf(const RawFrame& frame, const Response& r) {
  Image img{frame.width, frame.height,
            std::vector<float>(3 * static_cast<std::size_t>(frame.width) * frame.height)};
  const std::size_t n = static_cast<std::size_t>(frame.width) * frame.height;
  const bool mono = channelCount(frame.format) == 1;
  const int bytes = bytesPerPixel(frame.format) / channelCount(frame.format);
  for (std::size_t p = 0; p < n; ++p) {
    for (std::size_t c = 0; c < 3; ++c) {
      const std::size_t i = mono ? p : 3 * p + c;
      float v;
      if (frame.format == PixelFormat::RgbFloat) {
        std::memcpy(&v, frame.data.data() + 4 * i, 4);
      } else if (bytes == 2) {
        std::uint16_t code;
        std::memcpy(&code, frame.data.data() + 2 * i, 2);
        v = r.radiance(code);
      } else {
        v = r.radiance(frame.data[i]);
      }
      img.rgb[3 * p + c] = v;
    }
  }
  return img;
}

void expectMapsAgree(const PolarMap& a, const PolarMap& b, double rel) {
  ASSERT_EQ(a.rgb.size(), b.rgb.size());
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    ASSERT_NEAR(a.rgb[i], b.rgb[i], rel * std::max(std::abs(b.rgb[i]), 1e-30f)) << "value " << i;
  }
}

TEST(Unwarp, FusedPathEqualsResponseThenUnwarp) {
  const FisheyeLens lens = distortedTiltedLens(256);
  const Unwarper u(lens);
  struct Case {
    PixelFormat format;
    int bits;
    Response response;
  };
  const std::vector<Case> cases = {
      {PixelFormat::Mono16, 12, Response::logarithmic(180.0, 1900.0, 12)},
      {PixelFormat::Mono16, 16, Response::linear(3.0, 16)},
      {PixelFormat::Mono16, 10, Response()},
      {PixelFormat::Mono8, 8, Response::logarithmic(20.0, 100.0, 8)},
      {PixelFormat::Rgb8, 8, Response::linear(0.5, 8)},
      {PixelFormat::Rgb16, 12, Response::logarithmic(150.0, 2000.0, 12)},
      {PixelFormat::RgbFloat, 32, Response()},
  };
  std::uint32_t seed = 1;
  for (const Case& c : cases) {
    const RawFrame frame = randomFrame(256, 256, c.format, c.bits, seed++);
    const Result<PolarMap> fused = u.unwarp(frame, c.response);
    ASSERT_TRUE(fused.ok()) << fused.error();
    ASSERT_TRUE(allFinite(fused.value()));
    expectMapsAgree(fused.value(), u.unwarp(radianceOf(frame, c.response)), 1e-5);
    // The photometric helper's own conversion gives the same.
    const Result<Image> applied = applyResponse(frame, c.response);
    ASSERT_TRUE(applied.ok()) << applied.error();
    expectMapsAgree(fused.value(), u.unwarp(applied.value()), 1e-5);
    // unwarpInto reuses a map of the wrong size.
    PolarMap reused(3, 2);
    ASSERT_TRUE(u.unwarpInto(frame, c.response, reused).ok());
    expectMapsAgree(reused, fused.value(), 0.0);
  }
}

/// A Bayer frame whose code at each site is code(x, y, colour), colour 0 R, 1 G, 2 B.
RawFrame bayerFrame(int w, int h, PixelFormat f, int bits,
                    const std::function<std::uint32_t(int, int, int)>& code) {
  // Colour of phase (x & 1) + 2 (y & 1) for the four patterns.
  int colour[4];
  switch (f) {
    case PixelFormat::BayerRG8:
    case PixelFormat::BayerRG16:
      colour[0] = 0;
      colour[1] = 1;
      colour[2] = 1;
      colour[3] = 2;
      break;
    case PixelFormat::BayerGR8:
    case PixelFormat::BayerGR16:
      colour[0] = 1;
      colour[1] = 0;
      colour[2] = 2;
      colour[3] = 1;
      break;
    case PixelFormat::BayerGB8:
    case PixelFormat::BayerGB16:
      colour[0] = 1;
      colour[1] = 2;
      colour[2] = 0;
      colour[3] = 1;
      break;
    default:
      colour[0] = 2;
      colour[1] = 1;
      colour[2] = 1;
      colour[3] = 0;
      break;
  }
  RawFrame frame;
  frame.width = w;
  frame.height = h;
  frame.format = f;
  frame.bitDepth = bits;
  const int bytes = bytesPerPixel(f);
  frame.data.resize(static_cast<std::size_t>(w) * h * static_cast<std::size_t>(bytes));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::uint32_t c = code(x, y, colour[(x & 1) + 2 * (y & 1)]);
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (bytes == 2) {
        const auto c16 = static_cast<std::uint16_t>(c);
        std::memcpy(frame.data.data() + 2 * i, &c16, 2);
      } else {
        frame.data[i] = static_cast<std::uint8_t>(c);
      }
    }
  }
  return frame;
}

TEST(Unwarp, BayerPixelsFeedOnlyTheirColour) {
  const FisheyeLens lens = equidistantLens(256, 180.0);
  const Unwarper u(lens);
  for (const PixelFormat f : {PixelFormat::BayerRG8, PixelFormat::BayerGR8, PixelFormat::BayerGB8,
                              PixelFormat::BayerBG8, PixelFormat::BayerRG16, PixelFormat::BayerGR16,
                              PixelFormat::BayerGB16, PixelFormat::BayerBG16}) {
    const bool wide = bytesPerPixel(f) == 2;
    const int bits = wide ? 12 : 8;
    const Response r = wide ? Response::logarithmic(200.0, 2000.0, 12) : Response::linear(2.0, 8);
    // A grey scene: every site the same code -> every covered cell grey.
    const std::uint32_t grey = wide ? 2345u : 123u;
    const Result<PolarMap> g =
        u.unwarp(bayerFrame(256, 256, f, bits, [&](int, int, int) { return grey; }), r);
    ASSERT_TRUE(g.ok()) << g.error();
    const float want = r.radiance(grey);
    // Distinct codes per colour: each channel sees only its own sites, zenith cells included.
    const std::uint32_t codes[3] = {wide ? 1000u : 10u, wide ? 2500u : 100u, wide ? 4000u : 250u};
    const Result<PolarMap> s =
        u.unwarp(bayerFrame(256, 256, f, bits, [&](int, int, int c) { return codes[c]; }), r);
    ASSERT_TRUE(s.ok()) << s.error();
    for (std::size_t c = 0; c < g->cellCount(); ++c) {
      for (int k = 0; k < 3; ++k) {
        ASSERT_NEAR(g->rgb[3 * c + static_cast<std::size_t>(k)], want, 1e-5 * want)
            << pixelFormatName(f) << " cell " << c;
        const float wantK = r.radiance(codes[k]);
        ASSERT_NEAR(s->rgb[3 * c + static_cast<std::size_t>(k)], wantK, 1e-5 * wantK)
            << pixelFormatName(f) << " cell " << c << " channel " << k;
      }
    }
  }
  // A smooth grey field: the three colour lattices see nearly the same radiance.
  const FisheyeLens big = equidistantLens(512, 180.0);
  const Unwarper ub(big);
  const Response r = Response::linear(1.0, 16);
  const RawFrame frame = bayerFrame(512, 512, PixelFormat::BayerGB16, 16, [&](int x, int y, int) {
    const auto d = big.unproject({x + 0.5, y + 0.5});
    return d ? static_cast<std::uint32_t>(20000.0 * (1.5 + d->x + 0.5 * d->y * d->y)) : 0u;
  });
  const Result<PolarMap> m = ub.unwarp(frame, r);
  ASSERT_TRUE(m.ok());
  for (int i = 10; i < m->height - 1; ++i) {
    for (int j = 0; j < m->width; ++j) {
      const float* v = m->cell(j, i);
      ASSERT_NEAR(v[0] / v[1], 1.0, 0.02) << j << "," << i;
      ASSERT_NEAR(v[2] / v[1], 1.0, 0.02) << j << "," << i;
    }
  }
}

TEST(Unwarp, BadFramesAreRefused) {
  const Unwarper u(equidistantLens(128, 180.0));
  const Response r = Response::logarithmic(180.0, 1900.0, 12);
  // Another sensor size.
  Result<PolarMap> m = u.unwarp(randomFrame(130, 128, PixelFormat::Mono16, 12, 1), r);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("130x128"), std::string::npos) << m.error();
  // Data that does not match the format.
  RawFrame short16 = randomFrame(128, 128, PixelFormat::Mono16, 12, 2);
  short16.data.pop_back();
  EXPECT_FALSE(u.unwarp(short16, r).ok());
  RawFrame asRgb = randomFrame(128, 128, PixelFormat::Mono16, 12, 2);
  asRgb.format = PixelFormat::Rgb16;
  EXPECT_FALSE(u.unwarp(asRgb, r).ok());
  // Codes of another bit depth than the response's, and impossible bit depths.
  EXPECT_FALSE(u.unwarp(randomFrame(128, 128, PixelFormat::Mono16, 16, 3), r).ok());
  RawFrame deep = randomFrame(128, 128, PixelFormat::Mono8, 8, 4);
  deep.bitDepth = 9;
  EXPECT_FALSE(u.unwarp(deep, Response()).ok());
  EXPECT_FALSE(u.unwarp(RawFrame{}, r).ok());
  // An image of another size gives a black map of the polar size.
  const PolarMap black = u.unwarp(Image{64, 64, std::vector<float>(3 * 64 * 64, 1.0f)});
  EXPECT_EQ(black.width, 360);
  EXPECT_TRUE(std::all_of(black.rgb.begin(), black.rgb.end(), [](float v) { return v == 0.0f; }));
  // An unusable lens: everything masked, frames refused with the lens's reason.
  FisheyeLens broken = equidistantLens(128, 180.0);
  broken.fx = 0.0;
  const Unwarper bad(broken);
  EXPECT_FALSE(bad.lensStatus().ok());
  EXPECT_EQ(bad.maskedCells(), 360u * 90u);
  EXPECT_FALSE(bad.unwarp(randomFrame(128, 128, PixelFormat::Mono16, 12, 5), r).ok());
}

TEST(Unwarp, NeverNaN) {
  const FisheyeLens lens = equidistantLens(192, 180.0);
  const Unwarper u(lens);
  Image img = renderField(lens, [](const glm::dvec3&) { return glm::dvec3(1.0); });
  const float bad[] = {std::nanf(""), INFINITY, -INFINITY, -5.0f, 3.4e38f};
  for (std::size_t i = 0; i < img.rgb.size(); i += 7) img.rgb[i] = bad[(i / 7) % 5];
  const PolarMap m = u.unwarp(img);
  EXPECT_TRUE(std::all_of(m.rgb.begin(), m.rgb.end(),
                          [](float v) { return std::isfinite(v) && v >= 0.0f; }));
  // The same as a float frame.
  RawFrame frame{192, 192, PixelFormat::RgbFloat, 32,
                 std::vector<std::uint8_t>(4 * img.rgb.size())};
  std::memcpy(frame.data.data(), img.rgb.data(), frame.data.size());
  const Result<PolarMap> f = u.unwarp(frame, Response());
  ASSERT_TRUE(f.ok()) << f.error();
  expectMapsAgree(f.value(), m, 0.0);
  // A 16-bit log response whose table clamps to FLT_MAX at the top: huge but finite.
  const Response huge = Response::logarithmic(10.0, 30000.0, 16);
  const Result<PolarMap> g = u.unwarp(randomFrame(192, 192, PixelFormat::Mono16, 16, 9), huge);
  ASSERT_TRUE(g.ok()) << g.error();
  EXPECT_FALSE(std::any_of(g->rgb.begin(), g->rgb.end(), [](float v) { return std::isnan(v); }));
  // Black frames give black maps.
  const Result<PolarMap> z = u.unwarp(
      RawFrame{192, 192, PixelFormat::Mono16, 12, std::vector<std::uint8_t>(2 * 192 * 192, 0)},
      Response::linear(1.0, 12));
  ASSERT_TRUE(z.ok());
  EXPECT_TRUE(std::all_of(z->rgb.begin(), z->rgb.end(), [](float v) { return v == 0.0f; }));
}

}  // namespace
}  // namespace ls::capture

namespace ls::capture {
namespace {

TEST(Unwarp, HotPixelKeepsItsDirectionInTheCellMeanDirections) {
  // A 0.18 deg pixel lit far above a dim sky: its cell's mean direction is the pixel's own
  // (within a tenth of a pixel), at the default map size and at a coarse one, through the float
  // image path and the fused RGB16 path alike; without mean directions the map has none.
  const FisheyeLens lens = equidistantLens(1024, 180.0);
  const glm::dvec2 q{700.5, 401.5};
  const std::optional<glm::dvec3> sun = lens.unproject(q);
  ASSERT_TRUE(sun.has_value());
  const double pixelAngle = 180.0 * kDeg / 1022.0;
  for (const auto& [w, h] : {std::pair{360, 90}, std::pair{36, 9}}) {
    UnwarpOptions uo;
    uo.polarWidth = w;
    uo.polarHeight = h;
    const Unwarper u(lens, uo);
    Image img = renderField(lens, [](const glm::dvec3&) { return glm::dvec3(1e-3); });
    float* p = img.pixel(700, 401);
    p[0] = p[1] = p[2] = 1e5f;
    const PolarMap m = u.unwarp(img);
    ASSERT_TRUE(m.hasMeanDirections());
    const Cell c = directionToPolarCell(*sun, w, h);
    const auto angle = [&sun](const glm::dvec3& d) {
      const glm::dvec3 a = glm::normalize(d);
      return std::atan2(glm::length(glm::cross(a, *sun)), glm::dot(a, *sun));
    };
    const double err = angle(cellMeanDirection(m, c.j, c.i));
    EXPECT_LT(err, 0.1 * pixelAngle) << w << "x" << h;
    EXPECT_GT(angle(polarCellMeanDirection(c.j, c.i, w, h)), 5.0 * err) << w << "x" << h;
    for (float v : m.meanDirection) ASSERT_TRUE(std::isfinite(v));
    uo.meanDirections = false;
    EXPECT_FALSE(Unwarper(lens, uo).unwarp(img).hasMeanDirections());
  }
}

}  // namespace
}  // namespace ls::capture
