// lightstream-server calibrate fisheye | equidistant, run as a user would: synthetic checkerboard
// PNGs in, a lens file out that matches the lens that drew them; bad input gives one line.
// (Lives with the capture tests because it draws its inputs with ls_capture's renderer.)
#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/cli_util.h"
#include "ls/capture/checkerboard.h"
#include "ls/capture/lens.h"

namespace ls::capture {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// The command is registered by main; skip (saying so) only while `calibrate` does not exist.
bool haveCalibrate() {
  const test::RunResult r = test::run("lightstream-server calibrate fisheye --help");
  return r.status == 0 && r.out.find("--square-mm") != std::string::npos;
}

glm::dvec3 dirAt(double thetaDeg, double phiDeg) {
  const double t = thetaDeg * kDeg, p = phiDeg * kDeg;
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

void writePng(const std::filesystem::path& path, const GrayImage& img) {
  cv::Mat m(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.pixels.data()));  // NOLINT
  ASSERT_TRUE(cv::imwrite(path.string(), m));
}

TEST(CalibrateFisheyeCli, CheckerboardImagesToLensFile) {
  if (!haveCalibrate()) GTEST_SKIP() << "lightstream-server has no 'calibrate fisheye' yet";
  // A small lens keeps the test fast: 512 x 512, f = 160 px.
  FisheyeLens lens;
  lens.width = lens.height = 512;
  lens.fx = lens.fy = 160.0;
  lens.cx = 257.0;
  lens.cy = 255.0;
  lens.k = {-0.01, 0.002, 0.0, 0.0};
  lens.maxThetaRad = 95.0 * kDeg;
  const CheckerboardSpec board{7, 5, 0.03};
  const auto dir = test::tempDir() / "calib-fisheye";
  std::filesystem::create_directories(dir);
  struct V {
    double theta, phi, dist, tilt, spin;
  };
  const std::vector<V> vs = {{0, 0, 0.30, 0, 0},       {0, 0, 0.35, 30, 20},    {25, 0, 0.3, 25, 10},
                             {25, 90, 0.3, -20, 70},   {25, 180, 0.3, 30, -10}, {25, 270, 0.3, -25, 100},
                             {45, 45, 0.28, 20, 30},   {45, 135, 0.28, -15, -40},
                             {45, 225, 0.28, 25, 15},  {45, 315, 0.28, -20, 60}};
  int n = 0;
  for (const V& v : vs) {
    const BoardPose pose = boardPoseFacing(board, dirAt(v.theta, v.phi), v.dist, v.tilt * kDeg, v.spin * kDeg);
    writePng(dir / ("view" + std::to_string(n++) + ".png"), renderCheckerboard(lens, board, pose));
  }
  GrayImage blank;
  blank.width = blank.height = 512;
  blank.pixels.assign(512u * 512u, 90);
  writePng(dir / "view_blank.png", blank);

  const auto out = dir / "lens.yaml";
  const test::RunResult r = test::run("lightstream-server calibrate fisheye " + (dir / "*.png").string() +
                                      " --board 7x5 --square-mm 30 --guess-fov 190 -o " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  // The progress bar redraws one line with \r and ends at 11/11.
  EXPECT_NE(r.err.find('\r'), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("11/11 images, 10 with a board"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("view_blank.png: no board found"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("RMS reprojection error"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("focal length fx"), std::string::npos) << r.out;
  const Result<FisheyeLens> got = readLens(out);
  ASSERT_TRUE(got.ok()) << got.error();
  EXPECT_EQ(got->width, 512);
  EXPECT_NEAR(got->fx, 160.0, 0.8);  // 0.5%
  EXPECT_NEAR(got->fy, 160.0, 0.8);
  EXPECT_NEAR(got->cx, lens.cx, 1.0);
  EXPECT_NEAR(got->cy, lens.cy, 1.0);
  EXPECT_NEAR(got->maxThetaRad, 95.0 * kDeg, 1e-9);

  // With the zenith pixel, the written lens maps that pixel to +z.
  const auto out2 = dir / "lens_level.yaml";
  const test::RunResult r2 = test::run("lightstream-server calibrate fisheye " + (dir / "*.png").string() +
                                       " --board 7x5 --square-mm 30 --guess-fov 190 -q --zenith-pixel 280,250 -o " +
                                       out2.string());
  ASSERT_EQ(r2.status, 0) << r2.err;
  EXPECT_EQ(r2.err.find('\r'), std::string::npos);
  const Result<FisheyeLens> level = readLens(out2);
  ASSERT_TRUE(level.ok()) << level.error();
  const auto z = level->unproject({280.0, 250.0});
  ASSERT_TRUE(z.has_value());
  EXPECT_LT(glm::length(*z - glm::dvec3(0, 0, 1)), 1e-9);
}

TEST(CalibrateFisheyeCli, NoBoardsAndMissingFilesAreOneLineErrors) {
  if (!haveCalibrate()) GTEST_SKIP() << "lightstream-server has no 'calibrate fisheye' yet";
  const auto dir = test::tempDir() / "calib-empty";
  std::filesystem::create_directories(dir);
  GrayImage blank;
  blank.width = blank.height = 128;
  blank.pixels.assign(128u * 128u, 200);
  writePng(dir / "a.png", blank);
  writePng(dir / "b.png", blank);
  const test::RunResult r = test::run("lightstream-server calibrate fisheye -q " + dir.string() + " -o " +
                                      (dir / "lens.yaml").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("lightstream-server: a 9x6 board was found in 0 of 2 images"), std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "lens.yaml"));
  const test::RunResult m = test::run("lightstream-server calibrate fisheye " + (dir / "absent.png").string() +
                                      " -o " + (dir / "lens.yaml").string());
  EXPECT_EQ(m.status, 1);
  EXPECT_EQ(test::lineCount(m.err), 1) << m.err;
  const test::RunResult b = test::run("lightstream-server calibrate fisheye " + dir.string() +
                                      " --board 9by6 -o " + (dir / "lens.yaml").string());
  EXPECT_EQ(b.status, 1);
  EXPECT_NE(b.err.find("is not COLSxROWS"), std::string::npos) << b.err;
}

TEST(CalibrateFisheyeCli, EquidistantLens) {
  if (!haveCalibrate()) GTEST_SKIP() << "lightstream-server has no 'calibrate equidistant' yet";
  const auto dir = test::tempDir() / "calib-eq";
  std::filesystem::create_directories(dir);
  const auto out = dir / "eq.yaml";
  const test::RunResult r = test::run("lightstream-server calibrate equidistant --size 1280x1024 --centre 640,512 "
                                      "--radius 500 --fov 180 -o " + out.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const Result<FisheyeLens> lens = readLens(out);
  ASSERT_TRUE(lens.ok()) << lens.error();
  EXPECT_TRUE(lens->isEquidistant());
  EXPECT_EQ(lens->width, 1280);
  EXPECT_NEAR(lens->fx, 500.0 / (90.0 * kDeg), 1e-9);
  EXPECT_NEAR(lens->cx, 640.0, 1e-12);
  const auto rim = lens->project({0.0, 1.0, 0.0});
  ASSERT_TRUE(rim.has_value());
  EXPECT_NEAR(rim->y, 512.0 + 500.0, 1e-9);

  // A camera leaning 10 degrees: the zenith pixel 10 degrees off-centre levels it.
  const double off = lens->fx * 10.0 * kDeg;
  const auto out2 = dir / "eq_level.yaml";
  const test::RunResult r2 = test::run(
      "lightstream-server calibrate equidistant --size 1280x1024 --centre 640,512 --radius 500 --fov 180 "
      "--zenith-pixel " + std::to_string(640.0 + off) + ",512 -o " + out2.string());
  ASSERT_EQ(r2.status, 0) << r2.err;
  EXPECT_NE(r2.out.find("leans 10.000 deg"), std::string::npos) << r2.out;
  const Result<FisheyeLens> level = readLens(out2);
  ASSERT_TRUE(level.ok()) << level.error();
  const auto axis = level->unproject({640.0, 512.0});
  ASSERT_TRUE(axis.has_value());
  EXPECT_NEAR(std::acos(axis->z) / kDeg, 10.0, 1e-6);

  for (const std::string& bad : {std::string("--size 1280x1024 --centre 640 --radius 500 --fov 180"),
                                 std::string("--size 1280x1024 --centre 640,512 --radius 0 --fov 180"),
                                 std::string("--size 1280x1024 --centre 640,512 --radius 500 --fov 400"),
                                 std::string("--size 1280x1024 --centre 640,512 --radius 500 --fov 180 "
                                             "--zenith-pixel 5000,5000")}) {
    const test::RunResult e = test::run("lightstream-server calibrate equidistant " + bad + " -o " +
                                        (dir / "bad.yaml").string());
    EXPECT_EQ(e.status, 1) << bad;
    EXPECT_EQ(test::lineCount(e.err), 1) << bad << ": " << e.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.yaml"));
}

}  // namespace
}  // namespace ls::capture
