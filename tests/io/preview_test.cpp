// Fisheye previews (common/io/src/preview.cpp): projection, orientation, tone mapping, lights.
#include "ls/io/preview.h"

#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/core/mapping.h"
#include "ls/io/image_io.h"

namespace ls {
namespace {

PolarMap constantMap(float v) {
  PolarMap m(kDefaultPolarWidth, kDefaultPolarHeight);
  std::fill(m.rgb.begin(), m.rgb.end(), v);
  return m;
}

int brightness(const PreviewPicture& p, int x, int y) {
  const std::uint8_t* c = p.pixel(x, y);
  return c[0] + c[1] + c[2];
}

TEST(Preview, ProjectionRoundTripsAndPutsZenithAtCentre) {
  const int size = 512;
  const glm::dvec2 z = previewFromDirection({0.0, 0.0, 1.0}, size);
  EXPECT_NEAR(z.x, 256.0, 1e-9);
  EXPECT_NEAR(z.y, 256.0, 1e-9);
  // phi = 0 to the right, phi = 90 deg (+y) up the picture, horizon on the edge.
  const glm::dvec2 east = previewFromDirection({1.0, 0.0, 0.0}, size);
  EXPECT_NEAR(east.x, 512.0, 1e-9);
  EXPECT_NEAR(east.y, 256.0, 1e-9);
  const glm::dvec2 north = previewFromDirection({0.0, 1.0, 0.0}, size);
  EXPECT_NEAR(north.x, 256.0, 1e-9);
  EXPECT_NEAR(north.y, 0.0, 1e-9);
  const glm::dvec2 below = previewFromDirection({0.0, 1.0, 0.0}, size, true);
  EXPECT_NEAR(below.y, 512.0, 1e-9);
  // Radius is proportional to theta: 45 deg lands half-way out.
  const glm::dvec2 half = previewFromDirection(sphericalToDirection(0.0, kPi / 4), size);
  EXPECT_NEAR(half.x, 384.0, 1e-9);

  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 1000; ++k) {
    const glm::dvec3 w = sphericalToDirection(kTwoPi * U(rng), kHalfPi * U(rng));
    for (bool mirror : {false, true}) {
      const glm::dvec2 xy = previewFromDirection(w, size, mirror);
      glm::dvec3 back;
      ASSERT_TRUE(directionFromPreview(xy, size, mirror, back));
      EXPECT_LT(glm::length(back - w), 1e-9);
    }
  }
  glm::dvec3 unused;
  EXPECT_FALSE(directionFromPreview({0.0, 0.0}, size, false, unused));
}

TEST(Preview, HotCellIsTheBrightestSpotWhereExpected) {
  // phi ~ 30.5 deg, theta ~ 60.5 deg: cell (30, 60) of a 360 x 90 map, on a dim background.
  PolarMap m = constantMap(0.01f);
  float* hot = m.cell(30, 60);
  hot[0] = hot[1] = hot[2] = 1e4f;
  for (bool mirror : {false, true}) {
    PreviewOptions opt;
    opt.viewFromBelow = mirror;
    const PreviewPicture pic = renderPreview(m, LightSet{}, opt);
    ASSERT_EQ(pic.width, 512);
    ASSERT_EQ(pic.height, 512);
    const glm::dvec3 w = polarToDirection({30.5, 60.5}, 360, 90);
    const glm::dvec2 expect = previewFromDirection(w, 512, mirror);
    int best = -1;
    for (int y = 0; y < 512; ++y) {
      for (int x = 0; x < 512; ++x) best = std::max(best, brightness(pic, x, y));
    }
    EXPECT_EQ(best, 3 * 255);  // the hot cell saturates to white
    int count = 0;
    for (int y = 0; y < 512; ++y) {
      for (int x = 0; x < 512; ++x) {
        if (brightness(pic, x, y) < best) continue;
        ++count;
        // A 1 x 1 degree cell is ~2.8 x 2.4 pixels at this radius.
        EXPECT_LT(std::hypot(x + 0.5 - expect.x, y + 0.5 - expect.y), 3.0) << x << "," << y;
      }
    }
    EXPECT_GE(count, 1);
    // The background is mid-grey: exposure from the log-average puts it near key / (1 + key).
    const int centre = pic.pixel(256, 256)[1];
    EXPECT_GT(centre, 80);
    EXPECT_LT(centre, 160);
    // Outside the horizon circle the picture is black.
    EXPECT_EQ(brightness(pic, 2, 2), 0);
    EXPECT_EQ(brightness(pic, 509, 3), 0);
  }
}

TEST(Preview, LightsAreGreenCirclesAtTheirDirections) {
  const PolarMap black(kDefaultPolarWidth, kDefaultPolarHeight);
  LightSet lights;
  const glm::dvec3 d = sphericalToDirection(kPi / 3, kPi / 5);
  lights.push(glm::vec3(d), {1.0f, 1.0f, 1.0f});
  lights.push({0.0f, 0.0f, -1.0f}, {1.0f, 1.0f, 1.0f});  // below the horizon: not drawn
  const PreviewPicture pic = renderPreview(black, lights);
  const glm::dvec2 c = previewFromDirection(d, 512);
  int greenNear = 0;
  int greenFar = 0;
  int other = 0;
  for (int y = 0; y < 512; ++y) {
    for (int x = 0; x < 512; ++x) {
      const std::uint8_t* p = pic.pixel(x, y);
      if (p[0] != 0 || p[2] != 0) ++other;
      if (p[1] < 64) continue;
      const double dist = std::hypot(x + 0.5 - c.x, y + 0.5 - c.y);
      (dist < 8.0 ? greenNear : greenFar) += 1;
    }
  }
  EXPECT_GT(greenNear, 10);
  EXPECT_EQ(greenFar, 0);
  EXPECT_EQ(other, 0);  // pure green on black

  // A brighter light gets a (gently) bigger circle.
  LightSet two;
  two.push({1.0f, 0.0f, 1.0f}, {1.0f, 1.0f, 1.0f});
  two.push({-1.0f, 0.0f, 1.0f}, {16.0f, 16.0f, 16.0f});
  for (glm::vec3& v : two.direction) v = glm::normalize(v);
  const PreviewPicture pic2 = renderPreview(black, two);
  int right = 0;
  int left = 0;
  for (int y = 0; y < 512; ++y) {
    for (int x = 0; x < 512; ++x) {
      if (pic2.pixel(x, y)[1] < 64) continue;
      (x > 256 ? right : left) += 1;
    }
  }
  EXPECT_GT(left, right);
  EXPECT_LT(left, 4 * right);
}

TEST(Preview, WritesPngThatReadsBackAtSize) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("ls_preview_" + std::to_string(std::random_device{}()));
  std::filesystem::create_directories(dir);
  PolarMap m = constantMap(2.0f);
  m.cell(100, 20)[0] = 1e6f;
  LightSet lights;
  lights.push({0.0f, 0.0f, 1.0f}, {1.0f, 0.5f, 0.25f});
  PreviewOptions opt;
  opt.size = 300;
  const std::filesystem::path p = dir / "preview.png";
  ASSERT_TRUE(writePreview(p, m, lights, opt).ok());
  const Result<Image> back = readImage(p);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->width, 300);
  EXPECT_EQ(back->height, 300);
  // The file holds the rendered picture with its orientation labels, RGB order kept.
  PreviewPicture pic = renderPreview(m, lights, opt);
  drawOrientationLabels(pic, opt);
  for (int k = 0; k < 3 * 300 * 300; k += 97) {
    EXPECT_FLOAT_EQ(back->rgb[k], pic.rgb[k] / 255.0f) << k;
  }
  EXPECT_FALSE(writePreview(dir / "bad.png", PolarMap(0, 0), lights).ok());
  opt.size = 2;
  EXPECT_FALSE(writePreview(dir / "small.png", m, lights, opt).ok());
  std::filesystem::remove_all(dir);
}

// The labels mark phi = 0 at the right and phi = 90 at the top (bottom when seen from below),
// in yellow, where the picture was black; nothing else changes.
TEST(Preview, OrientationLabelsMarkPhiZeroAndNinety) {
  for (bool mirror : {false, true}) {
    PreviewOptions opt;
    opt.viewFromBelow = mirror;
    const PreviewPicture plain = renderPreview(PolarMap(360, 90), LightSet{}, opt);
    PreviewPicture pic = plain;
    drawOrientationLabels(pic, opt);
    // Yellow pixels (R, G high, B low) per region: right middle, top / bottom middle, corner.
    auto yellowIn = [&](int x0, int y0, int x1, int y1) {
      int n = 0;
      for (int y = y0; y < y1; ++y) {
        for (int x = x0; x < x1; ++x) {
          const std::uint8_t* p = pic.pixel(x, y);
          n += p[0] > 150 && p[1] > 150 && p[2] < 80;
        }
      }
      return n;
    };
    EXPECT_GT(yellowIn(400, 226, 512, 262), 20) << "phi=0 at the right";
    if (mirror) {
      EXPECT_GT(yellowIn(236, 440, 340, 512), 20) << "phi=90 at the bottom";
      EXPECT_EQ(yellowIn(236, 0, 340, 60), 0);
    } else {
      EXPECT_GT(yellowIn(236, 0, 340, 60), 20) << "phi=90 at the top";
      EXPECT_EQ(yellowIn(236, 452, 340, 512), 0);
    }
    EXPECT_EQ(yellowIn(0, 226, 100, 286), 0) << "nothing at phi=180";
    EXPECT_GT(yellowIn(0, 480, 200, 512), 20) << "the view's side, lower left";
  }
}

TEST(Preview, BlackAndExtremeMapsGiveNoNaNGarbage) {
  const PreviewPicture black = renderPreview(PolarMap(360, 90), LightSet{});
  for (std::uint8_t v : black.rgb) ASSERT_EQ(v, 0);
  // 1e-8 .. 1e8 radiance (log-average ~1): most of the disc is visible, outside stays black.
  PolarMap wide(360, 90);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(std::log(1e-8), std::log(1e8));
  for (float& v : wide.rgb) v = static_cast<float>(std::exp(U(rng)));
  const PreviewPicture pic = renderPreview(wide, LightSet{});
  int lit = 0;
  for (int y = 0; y < 512; ++y) {
    for (int x = 0; x < 512; ++x) lit += brightness(pic, x, y) > 0 ? 1 : 0;
  }
  EXPECT_GT(lit, 512 * 512 * 3 / 8);  // the disc is pi/4 of the square
  EXPECT_LT(lit, 512 * 512 * 8 / 10);
  EXPECT_EQ(brightness(pic, 0, 0), 0);
}

}  // namespace
}  // namespace ls
