// The synthetic HDR fisheye camera: its codes, inverted through the response's own LUT and
// integrated over the lens's solid angle, give back the true power; eight decades fit; noise
// has the requested sigma; frames are pure functions of (map, options, t); files read back.
#include "ls/capture/synth_camera.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "ls/core/mapping.h"
#include "ls/io/image_io.h"
#include "../server/capture/src/sources.h"  // makeSynthSource (private factory)

namespace ls::capture {
namespace {

const std::string kData = LS_DATA_DIR;

std::vector<std::uint16_t> codesOf(const RawFrame& f) {
  std::vector<std::uint16_t> c(f.data.size() / 2);
  std::memcpy(c.data(), f.data.data(), f.data.size());
  return c;
}

// Solid angle of the triangle (a, b, c) of unit vectors (Van Oosterom-Strackee).
double triangleSolidAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const double num = std::abs(glm::dot(a, glm::cross(b, c)));
  const double den = 1.0 + glm::dot(a, b) + glm::dot(b, c) + glm::dot(c, a);
  return 2.0 * std::atan2(num, den);
}

// Solid angle of every pixel, from the lens's own unprojection: each pixel is split into
// q x q sub-squares whose corners are unprojected (two spherical triangles each). A pixel on
// the rim reads the mean over its whole area, black outside the circle, so it counts with its
// whole solid angle (the lens model continued 10 degrees past the rim); pixels whose centre
// sub-squares all lie outside the circle see nothing and count 0.
std::vector<double> pixelSolidAngles(const FisheyeLens& circle, int q = 2) {
  FisheyeLens lens = circle;
  lens.maxThetaRad = circle.maxThetaRad + 10.0 * kPi / 180.0;
  const int gw = lens.width * q + 1, gh = lens.height * q + 1;
  std::vector<std::optional<glm::dvec3>> corner(static_cast<std::size_t>(gw) * gh);
  for (int v = 0; v < gh; ++v) {
    for (int u = 0; u < gw; ++u) {
      corner[static_cast<std::size_t>(v) * gw + u] =
          lens.unproject({static_cast<double>(u) / q, static_cast<double>(v) / q});
    }
  }
  std::vector<double> omega(static_cast<std::size_t>(lens.width) * lens.height, 0.0);
  for (int v = 0; v + 1 < gh; ++v) {
    for (int u = 0; u + 1 < gw; ++u) {
      const auto& a = corner[static_cast<std::size_t>(v) * gw + u];
      const auto& b = corner[static_cast<std::size_t>(v) * gw + u + 1];
      const auto& c = corner[static_cast<std::size_t>(v + 1) * gw + u + 1];
      const auto& d = corner[static_cast<std::size_t>(v + 1) * gw + u];
      if (!a || !b || !c || !d) continue;
      omega[static_cast<std::size_t>(v / q) * lens.width + u / q] +=
          triangleSolidAngle(*a, *b, *c) + triangleSolidAngle(*a, *c, *d);
    }
  }
  // Pixels that see nothing of the hemisphere: no sub-square centre inside the circle.
  for (int y = 0; y < lens.height; ++y) {
    for (int x = 0; x < lens.width; ++x) {
      bool sees = false;
      for (int b = 0; b < q && !sees; ++b) {
        for (int a = 0; a < q && !sees; ++a) {
          sees = circle.unproject({x + (a + 0.5) / q, y + (b + 0.5) / q}).has_value();
        }
      }
      if (!sees) omega[static_cast<std::size_t>(y) * lens.width + x] = 0.0;
    }
  }
  return omega;
}

// Power per channel measured from a frame: sum over pixels of LUT[code] * scale * solid angle.
glm::dvec3 measuredPower(const SynthCamera& cam, const RawFrame& f,
                         const std::vector<double>& omega) {
  const std::vector<std::uint16_t> codes = codesOf(f);
  const std::span<const float> lut = cam.response().lut();
  const int ch = channelCount(f.format);
  const double scale = cam.radianceScale(f);
  glm::dvec3 p{0.0};
  for (std::size_t i = 0; i < omega.size(); ++i) {
    if (omega[i] <= 0.0) continue;
    for (int c = 0; c < ch; ++c) {
      p[c] += static_cast<double>(lut[codes[i * static_cast<std::size_t>(ch) + static_cast<std::size_t>(c)]]) *
              scale * omega[i];
    }
  }
  if (ch == 1) p.y = p.z = p.x;
  return p;
}

SynthCameraOptions quiet(int size) {
  SynthCameraOptions o;
  o.lens = defaultSynthLens(size, size);
  o.noiseSigmaCodes = 0.0;
  return o;
}

void expectPowerWithin(const glm::dvec3& got, const glm::dvec3& want, double tol) {
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(got[c] / want[c], 1.0, tol) << "channel " << c << ": " << got[c] << " vs " << want[c];
  }
}

TEST(SynthCamera, DefaultLensIsA180DegreeCircleOf500Pixels) {
  const FisheyeLens lens = defaultSynthLens();
  EXPECT_EQ(lens.width, 1024);
  EXPECT_DOUBLE_EQ(lens.cx, 512.0);
  // The horizon in direction +x lands 500 px right of the centre.
  const std::optional<glm::dvec2> p = lens.project({1.0, 0.0, 1e-12});
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x - lens.cx, 500.0, 0.01);
  EXPECT_NEAR(p->y, lens.cy, 0.01);
}

TEST(SynthCamera, DownsampleIsExactBlockMeanAndKeepsPower) {
  PolarMap fine(1440, 360);
  for (std::size_t i = 0; i < fine.rgb.size(); ++i) {
    fine.rgb[i] = static_cast<float>(std::exp(std::sin(0.37 * static_cast<double>(i)) * 5.0));
  }
  Result<PolarMap> t = downsamplePolar(fine, 360, 90);
  ASSERT_TRUE(t.ok());
  const glm::dvec3 a = totalPower(fine), b = totalPower(t.value());
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(b[c] / a[c], 1.0, 1e-6);
  EXPECT_FALSE(downsamplePolar(fine, 7, 90).ok());
}

// The oracle: frame 0 of a real map with a sun, noise off, integrated back.
TEST(SynthCamera, RoundTripPowerOfParkWithinOnePercent) {
  Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/park.exr", quiet(512));
  ASSERT_TRUE(cam.ok()) << cam.error();
  const RawFrame f = cam->frame(0);
  ASSERT_TRUE(f.validate().ok());
  EXPECT_EQ(f.format, PixelFormat::Rgb16);
  EXPECT_EQ(f.bitDepth, 12);
  const std::vector<double> omega = pixelSolidAngles(cam->lens());
  double total = 0.0;
  for (double w : omega) total += w;
  EXPECT_NEAR(total, kTwoPi, 0.01 * kTwoPi);  // the rim pixels' outer halves: < 1%
  expectPowerWithin(measuredPower(cam.value(), f, omega), totalPower(cam->truth(0)), 0.01);
}

TEST(SynthCamera, RoundTripWithNoiseAndMonoWithinOnePercent) {
  SynthCameraOptions o = quiet(512);
  o.noiseSigmaCodes = 1.5;
  o.color = false;
  Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/sunset.exr", o);
  ASSERT_TRUE(cam.ok()) << cam.error();
  const RawFrame f = cam->frame(0);
  EXPECT_EQ(f.format, PixelFormat::Mono16);
  const glm::dvec3 truth = totalPower(cam->truth(0));
  const double y = luminance(truth.x, truth.y, truth.z);
  const glm::dvec3 got = measuredPower(cam.value(), f, pixelSolidAngles(cam->lens()));
  EXPECT_NEAR(got.x / y, 1.0, 0.01);
}

// A tiny sun (0.5 degree radius, 1e5 times the sky) a few pixels wide is integrated.
TEST(SynthCamera, SmallSunIsIntegratedNotAliased) {
  PolarMap fine(1440, 360);
  for (float& v : fine.rgb) v = 0.5f;
  addDisc(fine, sphericalToDirection(1.0, 0.7), 0.5 * kPi / 180.0, glm::dvec3(5e4));
  SynthCameraOptions o = quiet(512);
  Result<SynthCamera> cam = SynthCamera::fromFineMap(fine, o);
  ASSERT_TRUE(cam.ok()) << cam.error();
  const std::vector<double> omega = pixelSolidAngles(cam->lens());
  expectPowerWithin(measuredPower(cam.value(), cam->frame(0), omega), totalPower(cam->truth(0)),
                    0.01);
  // A single hot fine cell (1e7) on a sky of 1: one 0.25 degree cell, smaller than a pixel.
  PolarMap hot(1440, 360);
  for (float& v : hot.rgb) v = 1.0f;
  float* c = hot.cell(700, 120);
  c[0] = c[1] = c[2] = 1e7f;
  o.refineSupersample = 32;  // a cell 0.7 x 0.35 pixels wide needs the finer refinement
  Result<SynthCamera> hc = SynthCamera::fromFineMap(hot, o);
  ASSERT_TRUE(hc.ok());
  expectPowerWithin(measuredPower(hc.value(), hc->frame(0), omega), totalPower(hc->truth(0)), 0.01);
}

TEST(SynthCamera, DefaultSensorRoundTrip) {
  SynthCameraOptions o;  // 1024 x 1024, noise 1.5 codes, 2 x 2 samples
  Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/studio.exr", o);
  ASSERT_TRUE(cam.ok()) << cam.error();
  const RawFrame f = cam->frame(0);
  EXPECT_EQ(f.width, 1024);
  EXPECT_EQ(f.height, 1024);
  expectPowerWithin(measuredPower(cam.value(), f, pixelSolidAngles(cam->lens(), 1)),
                    totalPower(cam->truth(0)), 0.01);
}

// Rows from 1e-3 to 1e5: the whole range lands inside the window, not clipped.
TEST(SynthCamera, EightDecadesAreNotClipped) {
  PolarMap fine(1440, 360);
  for (int i = 0; i < fine.height; ++i) {
    const float v = static_cast<float>(std::pow(10.0, -3.0 + 8.0 * i / (fine.height - 1)));
    for (int j = 0; j < fine.width; ++j) {
      float* c = fine.cell(j, i);
      c[0] = c[1] = c[2] = v;
    }
  }
  Result<SynthCamera> cam = SynthCamera::fromFineMap(fine, quiet(256));
  ASSERT_TRUE(cam.ok());
  const RawFrame f = cam->frame(0);
  const std::vector<std::uint16_t> codes = codesOf(f);
  const std::vector<double> omega = pixelSolidAngles(cam->lens());
  std::uint16_t lo = 65535, hi = 0;
  for (std::size_t p = 0; p < omega.size(); ++p) {
    if (omega[p] <= 0.0) continue;  // pixels that see the scene
    for (int c = 0; c < 3; ++c) {
      lo = std::min(lo, codes[3 * p + static_cast<std::size_t>(c)]);
      hi = std::max(hi, codes[3 * p + static_cast<std::size_t>(c)]);
    }
  }
  EXPECT_GE(lo, 45);
  EXPECT_LE(lo, 80);   // 1e-3 at the zenith sits at the bottom of the window
  EXPECT_GE(hi, 4000);
  EXPECT_LE(hi, 4050); // 1e5 towards the horizon at the top, not clipped
  EXPECT_NEAR(cam->response().radiance(50), 1e-3, 2e-5);
  EXPECT_NEAR(cam->response().radiance(4045) / 1e5, 1.0, 0.005);
  expectPowerWithin(measuredPower(cam.value(), f, omega), totalPower(cam->truth(0)), 0.01);

  // Ten times the exposure clips the top (documented): the top code appears.
  SynthCameraOptions o = quiet(256);
  o.exposure = cam->exposure() * 10.0;
  Result<SynthCamera> over = SynthCamera::fromFineMap(fine, o);
  ASSERT_TRUE(over.ok());
  const std::vector<std::uint16_t> oc = codesOf(over->frame(0));
  EXPECT_EQ(*std::max_element(oc.begin(), oc.end()), 4095);
}

// On a flat map every pixel has the same mean code: the spread is the requested sigma (plus
// the rounding's 1/12 code^2).
TEST(SynthCamera, NoiseHasTheRequestedSigma) {
  PolarMap flat(1440, 360);
  for (float& v : flat.rgb) v = 1.0f;
  for (double sigma : {1.5, 4.0}) {
    SynthCameraOptions o;
    o.lens = defaultSynthLens(256, 256);
    o.noiseSigmaCodes = sigma;
    Result<SynthCamera> cam = SynthCamera::fromFineMap(flat, o);
    ASSERT_TRUE(cam.ok());
    const double expectedMean = o.lowCode + 0.5 * (o.highCode - o.lowCode);  // centred
    for (std::uint64_t t : {0u, 3u}) {
      const std::vector<std::uint16_t> codes = codesOf(cam->frame(t));
      double s = 0.0, s2 = 0.0;
      double n = 0.0;
      for (int y = 0; y < 256; ++y) {
        for (int x = 0; x < 256; ++x) {
          if (std::hypot(x + 0.5 - 128.0, y + 0.5 - 128.0) > 115.0) continue;
          for (int c = 0; c < 3; ++c) {
            const double v = codes[3 * (static_cast<std::size_t>(y) * 256 + x) + static_cast<std::size_t>(c)];
            s += v;
            s2 += v * v;
            ++n;
          }
        }
      }
      const double mean = s / n, var = s2 / n - mean * mean;
      EXPECT_NEAR(mean, expectedMean, 0.05);
      EXPECT_NEAR(std::sqrt(var) / std::sqrt(sigma * sigma + 1.0 / 12.0), 1.0, 0.03);
    }
  }
  // Fixed pattern only: the same offsets every frame, with the requested spread.
  SynthCameraOptions o;
  o.lens = defaultSynthLens(256, 256);
  o.noiseSigmaCodes = 0.0;
  o.fixedPatternSigmaCodes = 3.0;
  Result<SynthCamera> cam = SynthCamera::fromFineMap(flat, o);
  ASSERT_TRUE(cam.ok());
  const RawFrame a = cam->frame(1), b = cam->frame(2);
  EXPECT_EQ(a.data, b.data);
  const std::vector<std::uint16_t> codes = codesOf(a);
  double s = 0.0, s2 = 0.0;
  double n = 0.0;
  for (int y = 0; y < 256; ++y) {
    for (int x = 0; x < 256; ++x) {
      if (std::hypot(x + 0.5 - 128.0, y + 0.5 - 128.0) > 115.0) continue;
      const double v = codes[3 * (static_cast<std::size_t>(y) * 256 + x)];
      s += v;
      s2 += v * v;
      ++n;
    }
  }
  const double mean = s / n;
  EXPECT_NEAR(std::sqrt(s2 / n - mean * mean) / std::sqrt(9.0 + 1.0 / 12.0), 1.0, 0.05);
}

TEST(SynthCamera, SameSeedSameFramesInAnyOrder) {
  SynthCameraOptions o;
  o.lens = defaultSynthLens(128, 128);
  o.animation.kind = AnimationKind::SensorNoise;
  Result<SynthCamera> a = SynthCamera::open(kData + "/hdri/forest.exr", o);
  Result<SynthCamera> b = SynthCamera::open(kData + "/hdri/forest.exr", o);
  ASSERT_TRUE(a.ok() && b.ok());
  const RawFrame a3 = a->frame(3);
  EXPECT_EQ(a->frame(1).data, b->frame(1).data);
  EXPECT_EQ(a3.data, b->frame(3).data);  // b never rendered 2: frames are pure in t
  EXPECT_NE(a->frame(1).data, a3.data);
  o.seed = 2;
  o.animation.seed = 2;
  Result<SynthCamera> c = SynthCamera::open(kData + "/hdri/forest.exr", o);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(c->frame(3).data, a3.data);
}

TEST(SynthCamera, AnimationsMoveButFrameZeroIsTheMapAsGiven) {
  SynthCameraOptions s = quiet(128);
  s.noiseSigmaCodes = 1.5;
  Result<SynthCamera> still = SynthCamera::open(kData + "/hdri/park.exr", s);
  ASSERT_TRUE(still.ok());
  const RawFrame f0 = still->frame(0);
  EXPECT_EQ(still->truth(4).rgb, still->truth(0).rgb);  // static: only the noise moves
  EXPECT_NE(still->frame(4).data, f0.data);
  for (AnimationKind k : {AnimationKind::Rotate, AnimationKind::PowerFlicker,
                          AnimationKind::SensorNoise, AnimationKind::FluorescentBlink,
                          AnimationKind::SeamSun, AnimationKind::Occluder}) {
    SynthCameraOptions o = s;
    o.animation.kind = k;
    o.exposure = still->exposure();  // same codes for the same radiance
    Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/park.exr", o);
    ASSERT_TRUE(cam.ok());
    EXPECT_EQ(cam->frame(0).data, f0.data) << animationName(k);
    EXPECT_EQ(cam->truth(0).rgb, still->truth(0).rgb) << animationName(k);
    EXPECT_NE(cam->truth(5).rgb, still->truth(5).rgb) << animationName(k);
    EXPECT_NE(cam->frame(5).data, still->frame(5).data) << animationName(k);
  }
  // Flicker at t = 1 is -20% of the power; the truth says so.
  SynthCameraOptions o = s;
  o.animation.kind = AnimationKind::PowerFlicker;
  Result<SynthCamera> fl = SynthCamera::open(kData + "/hdri/park.exr", o);
  ASSERT_TRUE(fl.ok());
  const glm::dvec3 p0 = totalPower(fl->truth(0)), p1 = totalPower(fl->truth(1));
  EXPECT_NEAR(p1.y / p0.y, 0.8, 1e-5);
}

// Exposure steps: the codes move by a ln(factor), the calibrated radiance stays.
TEST(SynthCamera, ExposureStepsChangeCodesNotRadiance) {
  // The reference exposure puts the map's maximum 3 decades below the top, so that x4 fits.
  SynthCameraOptions o = quiet(256);
  Result<SynthCamera> probe = SynthCamera::open(kData + "/hdri/forest.exr", o);
  ASSERT_TRUE(probe.ok());
  const std::vector<float>& base = probe->scene(0).rgb;
  o.exposure = 1e5 / static_cast<double>(*std::max_element(base.begin(), base.end()));
  Result<std::vector<ExposureStep>> steps = parseExposureSteps("2:4,4:0.25");
  ASSERT_TRUE(steps.ok());
  o.exposureSteps = steps.value();
  Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/forest.exr", o);
  ASSERT_TRUE(cam.ok());
  const RawFrame f0 = cam->frame(0), f2 = cam->frame(2), f5 = cam->frame(5);
  EXPECT_DOUBLE_EQ(f0.exposure_us, 1000.0);
  EXPECT_DOUBLE_EQ(f2.exposure_us, 4000.0);
  EXPECT_DOUBLE_EQ(f5.exposure_us, 250.0);
  EXPECT_DOUBLE_EQ(cam->exposureFactor(3), 4.0);
  // The zenith pixel's code rises by a ln 4 (within a code).
  const std::size_t z = 3 * (128 * 256 + 128);
  const double a = cam->response().a();
  EXPECT_NEAR(codesOf(f2)[z] - codesOf(f0)[z], a * std::log(4.0), 1.0);
  const std::vector<double> omega = pixelSolidAngles(cam->lens());
  const glm::dvec3 truth = totalPower(cam->truth(0));
  expectPowerWithin(measuredPower(cam.value(), f2, omega), truth, 0.01);
  expectPowerWithin(measuredPower(cam.value(), f5, omega), truth, 0.01);
  EXPECT_FALSE(parseExposureSteps("2:-1").ok());
  EXPECT_FALSE(parseExposureSteps("x").ok());
}

TEST(SynthCamera, BlackMapAndVignettingStayFinite) {
  SynthCameraOptions o = quiet(64);
  Result<SynthCamera> black = SynthCamera::fromFineMap(PolarMap(1440, 360), o);
  ASSERT_TRUE(black.ok());
  for (std::uint16_t c : codesOf(black->frame(0))) ASSERT_EQ(c, 0);
  EXPECT_TRUE(std::isfinite(black->response().radiance(0)));
  // NaN and negative cells are sanitised on the way in.
  PolarMap bad(1440, 360);
  for (float& v : bad.rgb) v = 1.0f;
  bad.rgb[5] = std::nanf("");
  bad.rgb[9] = -3.0f;
  Result<SynthCamera> b = SynthCamera::fromFineMap(bad, o);
  ASSERT_TRUE(b.ok());
  for (float v : b->truth(0).rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f);
  // Vignetting darkens the rim, not the centre, by V = 1 / (1 + v rho^2)^2.
  PolarMap flat(1440, 360);
  for (float& v : flat.rgb) v = 1.0f;
  o.vignetting = 0.5;
  o.exposure = 1e4;
  Result<SynthCamera> vig = SynthCamera::fromFineMap(flat, o);
  ASSERT_TRUE(vig.ok());
  EXPECT_NEAR(vig->vignettingGain(32.0, 32.0), 1.0, 1e-12);
  const double rim = vig->vignettingGain(32.0 + 31.25, 32.0);
  EXPECT_NEAR(rim, 1.0 / (1.5 * 1.5), 1e-3);
  const std::vector<std::uint16_t> codes = codesOf(vig->frame(0));
  const double a = vig->response().a();
  const int centre = codes[3 * (32 * 64 + 32)];
  const int edge = codes[3 * (32 * 64 + 61)];
  EXPECT_NEAR(centre - edge, -a * std::log(vig->vignettingGain(61.5, 32.5)), 1.0);
}

TEST(SynthCamera, WrittenFilesReadBack) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("ls_synth_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  SynthCameraOptions o;
  o.lens = defaultSynthLens(160, 120);
  o.animation.kind = AnimationKind::Rotate;
  Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/night.exr", o);
  ASSERT_TRUE(cam.ok());
  std::uint64_t calls = 0;
  Status s = writeSynthSequence(cam.value(), 3, dir, [&](std::uint64_t k, std::uint64_t n) {
    EXPECT_EQ(k, ++calls);
    EXPECT_EQ(n, 3u);
  });
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(calls, 3u);
  for (int t = 0; t < 3; ++t) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", t);
    const cv::Mat png = cv::imread((dir / name).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(png.empty()) << name;
    EXPECT_EQ(png.cols, 160);
    EXPECT_EQ(png.rows, 120);
    EXPECT_EQ(png.depth(), CV_16U);
    EXPECT_EQ(png.channels(), 3);
    // The PNG holds the frame's codes (BGR order on disk).
    const std::vector<std::uint16_t> codes = codesOf(cam->frame(static_cast<std::uint64_t>(t)));
    const cv::Vec3w px = png.at<cv::Vec3w>(60, 80);
    EXPECT_EQ(px[2], codes[3 * (60 * 160 + 80)]);
    EXPECT_EQ(px[0], codes[3 * (60 * 160 + 80) + 2]);
    std::snprintf(name, sizeof name, "truth_%05d.exr", t);
    Result<Image> truth = readImage(dir / name);
    ASSERT_TRUE(truth.ok()) << truth.error();
    EXPECT_EQ(truth->width, 360);
    EXPECT_EQ(truth->height, 90);
    EXPECT_EQ(truth->rgb, cam->truth(static_cast<std::uint64_t>(t)).rgb);
  }
  std::FILE* csv = std::fopen((dir / "frames.csv").string().c_str(), "r");
  ASSERT_NE(csv, nullptr);
  char line[256];
  int rows = 0;
  while (std::fgets(line, sizeof line, csv)) ++rows;
  std::fclose(csv);
  EXPECT_EQ(rows, 4);  // header + 3 frames
  Result<FisheyeLens> lens = readLens(dir / "lens.yaml");
  ASSERT_TRUE(lens.ok()) << lens.error();
  EXPECT_NEAR(lens->fx, cam->lens().fx, 1e-9);
  EXPECT_NEAR(lens->k[0], -0.01, 1e-12);
  Result<Response> r = readResponse(dir / "response.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->a(), cam->response().a(), 1e-9);
  EXPECT_NEAR(r->radiance(2000) / cam->response().radiance(2000), 1.0, 1e-5);
  std::filesystem::remove_all(dir);
}

TEST(SynthCamera, BadInputIsAClearError) {
  Result<SynthCamera> cam = SynthCamera::open("/no/such/map.exr", SynthCameraOptions{});
  ASSERT_FALSE(cam.ok());
  EXPECT_NE(cam.error().find("/no/such/map.exr"), std::string::npos) << cam.error();
  EXPECT_EQ(cam.error().find('\n'), std::string::npos);
  SourceOptions so;
  so.animation = "spin";
  EXPECT_FALSE(synthOptionsFrom(so).ok());
  // The "synth:MAP" factory: the path in the error, and the camera behind a good source.
  SourceOptions good;
  Result<std::unique_ptr<FrameSource>> bad = makeSynthSource("/no/such/map.exr", good);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().rfind("synth:/no/such/map.exr", 0), 0u) << bad.error();
  EXPECT_FALSE(makeSynthSource("", good).ok());
  Result<std::unique_ptr<FrameSource>> src = makeSynthSource(kData + "/hdri/night.exr", good);
  ASSERT_TRUE(src.ok()) << src.error();
  const auto* synth = dynamic_cast<const SynthSource*>(src.value().get());
  ASSERT_NE(synth, nullptr);
  EXPECT_EQ(synth->camera().response().model(), Response::Model::Logarithmic);
  EXPECT_EQ(synth->camera().lens().width, 1024);
  SynthCameraOptions o;
  o.truthWidth = 7;
  EXPECT_FALSE(SynthCamera::fromFineMap(PolarMap(1440, 360), o).ok());
  EXPECT_FALSE(SynthCamera::fromFineMap(PolarMap(10, 10), SynthCameraOptions{}).ok());
}

// The fast path (cached noise-free codes, fast logarithm, cached refined sample runs) against
// the straightforward render of the same frame (std::log, nothing cached, the same noise):
// within one code everywhere, and equal almost everywhere. Static and rotating park (its sun
// is refined), RGB16 and Mono16, with exposure steps and vignetting.
TEST(SynthCamera, CachedRenderEqualsStraightforwardWithinOneCode) {
  for (bool color : {true, false}) {
    for (AnimationKind k : {AnimationKind::Static, AnimationKind::Rotate}) {
      SynthCameraOptions o;
      o.lens = defaultSynthLens(256, 256);
      o.color = color;
      o.animation.kind = k;
      o.vignetting = 0.2;
      o.fixedPatternSigmaCodes = 1.0;
      o.exposureSteps = {{2, 4.0}};
      Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/park.exr", o);
      ASSERT_TRUE(cam.ok());
      for (std::uint64_t t : {1u, 2u, 3u, 3u}) {  // 3 twice: the cache hits
        const PolarMap scene = cam->scene(t);
        const std::vector<std::uint16_t> fast = codesOf(cam->render(scene, t));
        const std::vector<std::uint16_t> slow = codesOf(cam->renderUncached(scene, t));
        ASSERT_EQ(fast.size(), slow.size());
        std::size_t differ = 0;
        int worst = 0;
        for (std::size_t i = 0; i < fast.size(); ++i) {
          const int d = std::abs(static_cast<int>(fast[i]) - static_cast<int>(slow[i]));
          worst = std::max(worst, d);
          differ += d != 0 ? 1u : 0u;
        }
        EXPECT_LE(worst, 1) << animationName(k) << " t " << t;
        EXPECT_LE(differ, fast.size() / 10000) << animationName(k) << " t " << t;
        EXPECT_EQ(cam->frame(t).data, cam->render(scene, t).data);
      }
    }
  }
}

// Frame t is the same whether rendered alone, after frame t - 1, after another scene, or by a
// copy of the camera: the caches never leak one frame into the next.
TEST(SynthCamera, FrameAloneEqualsFrameAfterThePrevious) {
  for (AnimationKind k : {AnimationKind::Static, AnimationKind::SeamSun}) {
    SynthCameraOptions o;
    o.lens = defaultSynthLens(128, 128);
    o.animation.kind = k;
    Result<SynthCamera> alone = SynthCamera::open(kData + "/hdri/park.exr", o);
    Result<SynthCamera> sequence = SynthCamera::open(kData + "/hdri/park.exr", o);
    ASSERT_TRUE(alone.ok() && sequence.ok());
    const RawFrame a7 = alone->frame(7);
    EXPECT_NE(sequence->frame(6).data, a7.data);
    EXPECT_EQ(sequence->frame(7).data, a7.data) << animationName(k);
    EXPECT_EQ(sequence->frame(7).data, a7.data) << animationName(k);  // cache hit
    const SynthCamera copy = sequence.value();
    EXPECT_EQ(copy.frame(0).data, alone->frame(0).data);
    EXPECT_EQ(sequence->frame(7).data, a7.data) << animationName(k);  // after another scene
    // A scene of the wrong size is a black frame and leaves the cache alone.
    const RawFrame black = sequence->render(PolarMap(8, 4), 7);
    EXPECT_TRUE(std::all_of(black.data.begin(), black.data.end(),
                            [](std::uint8_t b) { return b == 0; }));
    EXPECT_EQ(sequence->frame(7).data, a7.data) << animationName(k);
  }
}

TEST(SynthSource, YieldsNumberedTimedFrames) {
  SynthCameraOptions o;
  o.lens = defaultSynthLens(64, 64);
  o.fps = 20.0;
  Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/apartment.exr", o);
  ASSERT_TRUE(cam.ok());
  SynthSource src(std::move(cam.value()), "apartment.exr", /*hostClock=*/false);
  EXPECT_NE(src.describe().find("synth:apartment.exr"), std::string::npos);
  EXPECT_DOUBLE_EQ(src.fps(), 20.0);
  for (std::uint64_t t = 0; t < 3; ++t) {
    Result<std::optional<RawFrame>> f = src.next();
    ASSERT_TRUE(f.ok());
    ASSERT_TRUE(f.value().has_value());
    EXPECT_TRUE(f.value()->validate().ok());
    EXPECT_EQ(f.value()->sequence, t);
    EXPECT_EQ(f.value()->capture_time_ns, t * 50'000'000u);
    EXPECT_EQ(f.value()->data, src.camera().frame(t).data);
  }
  EXPECT_EQ(src.stats().delivered, 3u);
  EXPECT_EQ(src.truth().rgb, src.camera().truth(2).rgb);
}

// By default (serve) the synthetic camera stamps the host's monotonic clock when the frame has
// been rendered, as a camera does: between the moments before and after next(), increasing;
// the pixels are the same frames.
TEST(SynthSource, StampsTheHostMonotonicClockByDefault) {
  SynthCameraOptions o;
  o.lens = defaultSynthLens(64, 64);
  o.fps = 20.0;
  Result<SynthCamera> cam = SynthCamera::open(kData + "/hdri/apartment.exr", o);
  ASSERT_TRUE(cam.ok());
  SynthSource src(std::move(cam.value()), "apartment.exr");
  const auto nowNs = [] {
    return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                          std::chrono::steady_clock::now().time_since_epoch())
                                          .count());
  };
  std::uint64_t last = 0;
  for (std::uint64_t t = 0; t < 3; ++t) {
    const std::uint64_t before = nowNs();
    Result<std::optional<RawFrame>> f = src.next();
    const std::uint64_t after = nowNs();
    ASSERT_TRUE(f.ok());
    ASSERT_TRUE(f.value().has_value());
    EXPECT_EQ(f.value()->sequence, t);
    EXPECT_GE(f.value()->capture_time_ns, before);
    EXPECT_LE(f.value()->capture_time_ns, after);
    EXPECT_GT(f.value()->capture_time_ns, last);
    last = f.value()->capture_time_ns;
    EXPECT_EQ(f.value()->data, src.camera().frame(t).data);
  }
}

}  // namespace
}  // namespace ls::capture
