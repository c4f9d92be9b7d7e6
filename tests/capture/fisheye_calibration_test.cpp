// Fisheye calibration: synthetic checkerboard views of a known Kannala-Brandt lens give back
// its focal length within 0.5% and reproject within 0.5 px; the renderer's corners are where the
// detector finds them; image sets without a board give a clear error.
#include "ls/capture/fisheye_calibration.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "ls/capture/checkerboard.h"

namespace ls::capture {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

FisheyeLens trueLens() {
  FisheyeLens lens;
  lens.width = 1024;
  lens.height = 1024;
  lens.fx = 320.0;
  lens.fy = 320.0;
  lens.cx = 515.25;
  lens.cy = 508.75;
  lens.k = {-0.012, 0.0025, -0.0006, 0.00004};
  lens.maxThetaRad = 95.0 * kDeg;
  return lens;
}

CheckerboardSpec board() { return {9, 6, 0.025}; }

glm::dvec3 dirAt(double thetaDeg, double phiDeg) {
  const double t = thetaDeg * kDeg, p = phiDeg * kDeg;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

// Views spread over the image circle (out to 60 degrees off-axis), leaning and spinning.
std::vector<BoardPose> poses() {
  struct V {
    double theta, phi, dist, tilt, spin;
  };
  const std::vector<V> vs = {{0, 0, 0.30, 0, 0},        {0, 0, 0.40, 35, 20},
                             {0, 0, 0.32, -30, -25},    {25, 0, 0.32, 25, 10},
                             {25, 90, 0.32, -20, 70},   {25, 180, 0.32, 30, -10},
                             {25, 270, 0.32, -25, 100}, {45, 45, 0.30, 20, 30},
                             {45, 135, 0.30, -15, -40}, {45, 225, 0.30, 25, 15},
                             {45, 315, 0.30, -20, 60},  {60, 0, 0.28, 15, 80},
                             {60, 120, 0.28, -20, 0},   {60, 240, 0.28, 20, -60},
                             {15, 200, 0.45, 40, 45},   {35, 300, 0.35, -35, -15}};
  std::vector<BoardPose> out;
  for (const V& v : vs) {
    out.push_back(boardPoseFacing(board(), dirAt(v.theta, v.phi), v.dist, v.tilt * kDeg, v.spin * kDeg));
  }
  return out;
}

TEST(Checkerboard, RendererIsAntiAliasedAndCornersAreWhereTheDetectorFindsThem) {
  const FisheyeLens lens = trueLens();
  const BoardPose pose = boardPoseFacing(board(), dirAt(30, 60), 0.32, 20 * kDeg, 15 * kDeg);
  const GrayImage img = renderCheckerboard(lens, board(), pose);
  ASSERT_EQ(img.width, 1024);
  ASSERT_EQ(img.pixels.size(), 1024u * 1024u);
  // Pure shades inside squares, blends on edges (supersampling), background elsewhere.
  int pure = 0, blended = 0;
  for (std::uint8_t v : img.pixels) {
    if (v == 30 || v == 225 || v == 110) ++pure;
    else ++blended;
  }
  EXPECT_GT(pure, 900000);
  EXPECT_GT(blended, 500);
  // The square left of and above corner (0, 0) is dark, the one to its right light.
  const auto truth = checkerboardCorners(lens, board(), pose);
  ASSERT_TRUE(truth.has_value());
  const auto darkAt = lens.project(pose.rotation * glm::dvec3(-0.0125, -0.0125, 0) + pose.translation);
  const auto lightAt = lens.project(pose.rotation * glm::dvec3(0.0125, -0.0125, 0) + pose.translation);
  ASSERT_TRUE(darkAt && lightAt);
  EXPECT_EQ(img.at(static_cast<int>(darkAt->x), static_cast<int>(darkAt->y)), 30);
  EXPECT_EQ(img.at(static_cast<int>(lightAt->x), static_cast<int>(lightAt->y)), 225);

  const auto found = findCheckerboard(img, board());
  ASSERT_TRUE(found.has_value());
  ASSERT_EQ(found->size(), truth->size());
  // OpenCV may number the corners from either end.
  double forward = 0.0, backward = 0.0;
  const std::size_t n = truth->size();
  for (std::size_t i = 0; i < n; ++i) {
    forward = std::max(forward, glm::length((*found)[i] - (*truth)[i]));
    backward = std::max(backward, glm::length((*found)[i] - (*truth)[n - 1 - i]));
  }
  const double err = std::min(forward, backward);
  std::printf("corner detection: worst error %.3f px\n", err);
  EXPECT_LT(err, 0.25);
}

TEST(FisheyeCalibration, RecoversAKnownKannalaBrandtLens) {
  const FisheyeLens lens = trueLens();
  std::vector<GrayImage> views;
  for (const BoardPose& pose : poses()) {
    ASSERT_TRUE(checkerboardCorners(lens, board(), pose).has_value());
    CheckerboardRenderOptions ro;
    ro.noiseSigma = 1.0;
    ro.seed = static_cast<unsigned>(views.size() + 1);
    views.push_back(renderCheckerboard(lens, board(), pose, ro));
  }
  // One view drawn through another lens (as if a misdetected or foreign image): its error
  // stands out, it is dropped and the fit repeated without it.
  FisheyeLens other = lens;
  other.fx = other.fy = 300.0;
  other.k = {0.09, -0.01, 0.0, 0.0};
  views.push_back(renderCheckerboard(other, board(), boardPoseFacing(board(), dirAt(50, 20), 0.3, 0.3, 0.2)));
  const std::size_t rogue = views.size() - 1;
  // One view without a board: skipped and counted.
  GrayImage blank;
  blank.width = 1024;
  blank.height = 1024;
  blank.pixels.assign(1024u * 1024u, 128);
  views.push_back(blank);

  FisheyeCalibrationOptions options;
  options.board = board();
  options.guessFovDeg = 185.0;
  std::vector<std::size_t> progressDone;
  std::size_t lastFound = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const Result<FisheyeCalibration> r =
      calibrateFisheye(std::span<const GrayImage>(views), options,
                       [&](std::size_t done, std::size_t total, std::size_t withBoard) {
                         EXPECT_EQ(total, views.size());
                         EXPECT_GE(withBoard, lastFound);
                         lastFound = withBoard;
                         progressDone.push_back(done);
                       });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(r.ok()) << r.error();
  const FisheyeCalibration& c = r.value();
  ASSERT_EQ(progressDone.size(), views.size());
  for (std::size_t i = 0; i < progressDone.size(); ++i) EXPECT_EQ(progressDone[i], i + 1);
  ASSERT_EQ(c.views.size(), views.size());
  EXPECT_FALSE(c.views.back().boardFound);
  EXPECT_EQ(c.views.back().note, "no board found");
  EXPECT_GE(c.viewsUsed, 12u);
  std::printf("foreign view: %s, %.2f px\n", c.views[rogue].note.c_str(), c.views[rogue].rmsPx);
  EXPECT_TRUE(c.views[rogue].boardFound);
  EXPECT_NE(c.views[rogue].note.find("dropped"), std::string::npos) << c.views[rogue].note;
  EXPECT_EQ(c.viewsUsed, views.size() - 2);
  ASSERT_EQ(c.notes.size(), 1u);
  EXPECT_NE(c.notes[0].find("dropped 1 view"), std::string::npos) << c.notes[0];

  const double fxErr = std::abs(c.lens.fx / lens.fx - 1.0);
  const double fyErr = std::abs(c.lens.fy / lens.fy - 1.0);
  std::printf("calibration (%zu of %zu views, %.1f s): fx %.3f fy %.3f (true 320) -> %.4f%% / %.4f%%, "
              "cx %.3f cy %.3f (true %.2f %.2f), k %.5f %.5f %.5f %.5f, RMS %.4f px, corners to %.1f deg\n",
              c.viewsUsed, views.size(), seconds, c.lens.fx, c.lens.fy, 100.0 * fxErr, 100.0 * fyErr,
              c.lens.cx, c.lens.cy, lens.cx, lens.cy, c.lens.k[0], c.lens.k[1], c.lens.k[2],
              c.lens.k[3], c.rmsPx, c.maxObservedThetaDeg);
  EXPECT_LT(fxErr, 0.005);
  EXPECT_LT(fyErr, 0.005);
  EXPECT_LT(c.rmsPx, 0.5);
  for (const CalibrationView& v : c.views) {
    if (v.boardFound && v.note.empty()) {
      EXPECT_LT(v.rmsPx, 0.5) << v.name;
    }
  }
  EXPECT_NEAR(c.lens.cx, lens.cx, 1.0);
  EXPECT_NEAR(c.lens.cy, lens.cy, 1.0);
  EXPECT_GT(c.maxObservedThetaDeg, 60.0);
  // The fitted lens maps directions like the true one over the angles the boards covered.
  double worst = 0.0;
  for (double theta = 0.0; theta <= c.maxObservedThetaDeg; theta += 2.0) {
    for (double phi = 0.0; phi < 360.0; phi += 30.0) {
      const auto a = lens.project(dirAt(theta, phi));
      const auto b = c.lens.project(dirAt(theta, phi));
      ASSERT_TRUE(a && b);
      worst = std::max(worst, glm::length(*a - *b));
    }
  }
  std::printf("fitted vs true projection over the covered angles: worst %.3f px\n", worst);
  EXPECT_LT(worst, 1.0);
  EXPECT_TRUE(validateLens(c.lens).ok());
}

TEST(FisheyeCalibration, NoBoardsIsAClearError) {
  std::vector<GrayImage> views;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> u(0, 255);
  for (int i = 0; i < 4; ++i) {
    GrayImage img;
    img.width = 320;
    img.height = 240;
    img.pixels.resize(320u * 240u);
    for (auto& p : img.pixels) p = static_cast<std::uint8_t>(i == 0 ? 0 : u(rng));
    views.push_back(std::move(img));
  }
  std::size_t calls = 0;
  const Result<FisheyeCalibration> r = calibrateFisheye(
      std::span<const GrayImage>(views), {}, [&](std::size_t, std::size_t, std::size_t found) {
        ++calls;
        EXPECT_EQ(found, 0u);
      });
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(calls, 4u);
  EXPECT_EQ(r.error().find('\n'), std::string::npos);
  EXPECT_NE(r.error().find("found in 0 of 4 images"), std::string::npos) << r.error();

  const Result<FisheyeCalibration> none = calibrateFisheye(std::span<const GrayImage>());
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().find("no calibration images"), std::string::npos) << none.error();

  FisheyeCalibrationOptions square;
  square.board = {6, 6, 0.025};
  const Result<FisheyeCalibration> sq = calibrateFisheye(std::span<const GrayImage>(views), square);
  ASSERT_FALSE(sq.ok());
  EXPECT_NE(sq.error().find("different count"), std::string::npos) << sq.error();
}

TEST(FisheyeCalibration, UnreadableFilesAreSkippedAndNamed) {
  const auto dir = std::filesystem::temp_directory_path() / "ls_fisheye_calib_test";
  std::filesystem::create_directories(dir);
  const std::filesystem::path notImage = dir / "notes.png";
  { std::FILE* f = std::fopen(notImage.string().c_str(), "w"); std::fputs("hello", f); std::fclose(f); }
  const std::filesystem::path grey = dir / "grey.png";
  cv::imwrite(grey.string(), cv::Mat(200, 300, CV_16UC1, cv::Scalar(30000)));
  const std::vector<std::filesystem::path> files = {dir / "absent.png", notImage, grey};
  const Result<FisheyeCalibration> r = calibrateFisheye(std::span<const std::filesystem::path>(files));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("found in 0 of 3 images"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("absent.png (cannot read as an image)"), std::string::npos) << r.error();
  EXPECT_EQ(r.error().find('\n'), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ls::capture
