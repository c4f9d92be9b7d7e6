// FisheyeLens: project and unproject invert each other over the whole image circle, agree with
// cv::fisheye::projectPoints, the equidistant lens is r = f theta, tilt maps the optical axis,
// lens files round-trip and bad ones give one-line errors.
#include "ls/capture/lens.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace ls::capture {
namespace {

constexpr double kPi = std::numbers::pi;

FisheyeLens kbLens(std::array<double, 4> k, double maxThetaDeg = 95.0) {
  FisheyeLens lens;
  lens.width = 1024;
  lens.height = 1024;
  lens.fx = 320.0;
  lens.fy = 322.5;
  lens.cx = 511.3;
  lens.cy = 514.8;
  lens.k = k;
  lens.maxThetaRad = maxThetaDeg * kPi / 180.0;
  return lens;
}

// Lens sets used throughout: ideal, mild and strong Kannala-Brandt, all monotone to the rim.
std::vector<FisheyeLens> lenses() {
  return {FisheyeLens::equidistant(1024, 1024, 512.0, 512.0, 500.0, 185.0),
          kbLens({0.0, 0.0, 0.0, 0.0}),
          kbLens({-0.02, 0.003, -0.0005, 0.00002}),
          kbLens({0.08, -0.01, 0.002, -0.0003}, 100.0),
          kbLens({-0.05, -0.004, 0.001, 0.0}, 85.0)};
}

glm::dmat3 rotation(const glm::dvec3& axis, double angle) {
  return glm::dmat3(glm::rotate(glm::dmat4(1.0), angle, glm::normalize(axis)));
}

TEST(Lens, AllLensesAreValid) {
  for (const FisheyeLens& lens : lenses()) {
    const Status s = validateLens(lens);
    EXPECT_TRUE(s.ok()) << s.error();
  }
}

TEST(Lens, UnprojectThenProjectOverWholeCircle) {
  // Every pixel on a grid (and on rings out to the rim): project(unproject(p)) == p to 1e-6 px.
  for (FisheyeLens lens : lenses()) {
    lens.cameraToWorld = rotation({0.3, -1.0, 0.2}, 0.4);
    const double rimD = lens.distortTheta(lens.maxThetaRad);
    double worst = 0.0;
    int inside = 0;
    for (int j = 0; j < 1024; j += 7) {
      for (int i = 0; i < 1024; i += 7) {
        const glm::dvec2 p(i + 0.25, j + 0.75);
        const auto d = lens.unproject(p);
        const double a = (p.x - lens.cx) / lens.fx, b = (p.y - lens.cy) / lens.fy;
        if (std::hypot(a, b) > rimD * (1.0 + 1e-9)) {
          EXPECT_FALSE(d.has_value()) << "outside the circle at " << p.x << "," << p.y;
          continue;
        }
        ASSERT_TRUE(d.has_value()) << p.x << "," << p.y;
        EXPECT_NEAR(glm::length(*d), 1.0, 1e-12);
        const auto q = lens.project(*d);
        ASSERT_TRUE(q.has_value());
        worst = std::max(worst, glm::length(*q - p));
        ++inside;
      }
    }
    // The rim itself, at many azimuths: exactly on it, and just inside.
    for (int a = 0; a < 360; ++a) {
      const double phi = 2.0 * kPi * a / 360.0;
      const auto rim = lens.project(lens.cameraToWorld *
                                    glm::dvec3(std::sin(lens.maxThetaRad) * std::cos(phi),
                                               std::sin(lens.maxThetaRad) * std::sin(phi),
                                               std::cos(lens.maxThetaRad)));
      ASSERT_TRUE(rim.has_value()) << phi;
      const auto d = lens.unproject(*rim);
      ASSERT_TRUE(d.has_value()) << phi;
      const auto q = lens.project(*d);
      ASSERT_TRUE(q.has_value()) << phi;
      worst = std::max(worst, glm::length(*q - *rim));
    }
    for (int a = 0; a < 720; ++a) {
      const double phi = 2.0 * kPi * a / 720.0;
      const double rd = rimD * (1.0 - 1e-12);
      const glm::dvec2 p(lens.cx + lens.fx * rd * std::cos(phi), lens.cy + lens.fy * rd * std::sin(phi));
      const auto d = lens.unproject(p);
      ASSERT_TRUE(d.has_value());
      const auto q = lens.project(*d);
      ASSERT_TRUE(q.has_value());
      worst = std::max(worst, glm::length(*q - p));
    }
    EXPECT_GT(inside, 10000);
    EXPECT_LT(worst, 1e-6) << "fx " << lens.fx << " k1 " << lens.k[0];
  }
}

TEST(Lens, ProjectThenUnprojectDirections) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (const FisheyeLens& lens : lenses()) {
    double worst = 0.0;
    for (int n = 0; n < 20000; ++n) {
      // Uniform over the cap theta <= maxTheta.
      const double cosT = 1.0 - u01(rng) * (1.0 - std::cos(lens.maxThetaRad));
      const double phi = 2.0 * kPi * u01(rng);
      const double sinT = std::sqrt(std::max(0.0, 1.0 - cosT * cosT));
      const glm::dvec3 w(sinT * std::cos(phi), sinT * std::sin(phi), cosT);
      const auto p = lens.project(w);
      ASSERT_TRUE(p.has_value());
      const auto back = lens.unproject(*p);
      ASSERT_TRUE(back.has_value());
      worst = std::max(worst, glm::length(*back - w));
    }
    EXPECT_LT(worst, 1e-9);
  }
}

TEST(Lens, AgreesWithOpenCvFisheyeProjectPoints) {
  // OpenCV's pixel centres are at integers, ours at integer + 0.5: u_cv = u - 0.5.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const std::vector<std::array<double, 4>> ks = {{0.0, 0.0, 0.0, 0.0},
                                                 {-0.02, 0.003, -0.0005, 0.00002},
                                                 {0.08, -0.01, 0.002, -0.0003},
                                                 {0.3, 0.1, -0.05, 0.01},
                                                 {-0.1, 0.01, 0.0, 0.0}};
  for (const auto& k : ks) {
    const FisheyeLens lens = kbLens(k, 89.0);
    std::vector<cv::Point3d> object;
    std::vector<glm::dvec2> ours;
    for (int n = 0; n < 2000; ++n) {
      const double theta = u01(rng) * 88.0 * kPi / 180.0;
      const double phi = 2.0 * kPi * u01(rng);
      const double scale = 0.5 + 3.0 * u01(rng);  // OpenCV takes points, not unit directions
      const glm::dvec3 w(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta));
      object.emplace_back(scale * w.x, scale * w.y, scale * w.z);
      const auto p = lens.project(w);
      ASSERT_TRUE(p.has_value());
      ours.push_back(*p);
    }
    const cv::Matx33d kMat(lens.fx, 0.0, lens.cx - 0.5, 0.0, lens.fy, lens.cy - 0.5, 0.0, 0.0, 1.0);
    const cv::Vec4d dVec(k[0], k[1], k[2], k[3]);
    std::vector<cv::Point2d> image;
    cv::fisheye::projectPoints(object, image, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), kMat, dVec);
    ASSERT_EQ(image.size(), ours.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < image.size(); ++i) {
      worst = std::max(worst, std::hypot(ours[i].x - 0.5 - image[i].x, ours[i].y - 0.5 - image[i].y));
    }
    EXPECT_LT(worst, 1e-8) << "k1 " << k[0];
  }
}

TEST(Lens, EquidistantIsFTheta) {
  const FisheyeLens lens = FisheyeLens::equidistant(1200, 1000, 600.0, 500.0, 480.0, 180.0);
  EXPECT_DOUBLE_EQ(lens.fx, 480.0 / (kPi / 2.0));
  EXPECT_DOUBLE_EQ(lens.fy, lens.fx);
  EXPECT_TRUE(lens.isEquidistant());
  EXPECT_NEAR(lens.maxThetaRad, kPi / 2.0, 1e-15);
  for (int i = 0; i <= 90; ++i) {
    const double theta = i * kPi / 180.0;
    for (double phi : {0.0, 1.0, 2.5, 4.0}) {
      const glm::dvec3 w(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta));
      const auto p = lens.project(w);
      ASSERT_TRUE(p.has_value());
      const double r = std::hypot(p->x - 600.0, p->y - 500.0);
      EXPECT_NEAR(r, lens.fx * theta, 1e-9);
    }
  }
  // The horizon lands on the circle of the given radius; beyond the field of view is masked.
  const auto rim = lens.project({1.0, 0.0, 0.0});
  ASSERT_TRUE(rim.has_value());
  EXPECT_NEAR(rim->x, 600.0 + 480.0, 1e-9);
  EXPECT_FALSE(lens.project({1.0, 0.0, -0.01}).has_value());
  EXPECT_FALSE(lens.unproject({600.0 + 480.01, 500.0}).has_value());
  EXPECT_TRUE(lens.unproject({600.0 + 479.99, 500.0}).has_value());
}

TEST(Lens, ImageAxesFollowTheConventions) {
  // Identity cameraToWorld: optical axis = zenith, image right = +x, image down = +y.
  const FisheyeLens lens = kbLens({-0.02, 0.003, 0.0, 0.0});
  const auto c = lens.unproject({lens.cx, lens.cy});
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(glm::length(*c - glm::dvec3(0, 0, 1)), 0.0, 1e-15);
  const auto right = lens.project(glm::normalize(glm::dvec3(1, 0, 1)));
  ASSERT_TRUE(right.has_value());
  EXPECT_GT(right->x, lens.cx + 100.0);
  EXPECT_NEAR(right->y, lens.cy, 1e-9);
  const auto down = lens.project(glm::normalize(glm::dvec3(0, 1, 1)));
  ASSERT_TRUE(down.has_value());
  EXPECT_GT(down->y, lens.cy + 100.0);
  EXPECT_NEAR(down->x, lens.cx, 1e-9);
}

TEST(Lens, TiltMapsOpticalAxis) {
  FisheyeLens lens = kbLens({-0.02, 0.003, -0.0005, 0.00002});
  const glm::dmat3 r = rotation({1.0, 0.4, 0.0}, 12.0 * kPi / 180.0);
  lens.cameraToWorld = r;
  ASSERT_TRUE(validateLens(lens).ok());
  const glm::dvec3 axis = r * glm::dvec3(0, 0, 1);
  const auto d = lens.unproject({lens.cx, lens.cy});
  ASSERT_TRUE(d.has_value());
  EXPECT_LT(glm::length(*d - axis), 1e-14);
  const auto p = lens.project(axis);
  ASSERT_TRUE(p.has_value());
  EXPECT_LT(glm::length(*p - glm::dvec2(lens.cx, lens.cy)), 1e-9);
  // The zenith is no longer at the principal point, and lies 12 degrees off the optical axis.
  const auto z = lens.project({0, 0, 1});
  ASSERT_TRUE(z.has_value());
  const double thetaD = std::hypot((z->x - lens.cx) / lens.fx, (z->y - lens.cy) / lens.fy);
  EXPECT_NEAR(*lens.undistortTheta(thetaD), 12.0 * kPi / 180.0, 1e-12);
}

TEST(Lens, TiltFromZenithPixelLevelsTheCamera) {
  FisheyeLens tilted = kbLens({-0.02, 0.003, -0.0005, 0.00002});
  // A pure lean (about a horizontal axis) is recovered exactly.
  const glm::dmat3 r = rotation({0.6, -0.8, 0.0}, 9.0 * kPi / 180.0);
  tilted.cameraToWorld = r;
  const auto zenithPixel = tilted.project({0, 0, 1});
  ASSERT_TRUE(zenithPixel.has_value());
  const Result<glm::dmat3> fix = tiltFromZenithPixel(tilted, *zenithPixel);
  ASSERT_TRUE(fix.ok()) << fix.error();
  for (int col = 0; col < 3; ++col) {
    for (int row = 0; row < 3; ++row) EXPECT_NEAR(fix.value()[col][row], r[col][row], 1e-12);
  }
  FisheyeLens levelled = tilted;
  levelled.cameraToWorld = fix.value();
  EXPECT_TRUE(validateLens(levelled).ok());
  const auto z = levelled.unproject(*zenithPixel);
  ASSERT_TRUE(z.has_value());
  EXPECT_LT(glm::length(*z - glm::dvec3(0, 0, 1)), 1e-12);
  // The principal point as zenith pixel means no tilt; a pixel outside the circle is an error.
  const auto none = tiltFromZenithPixel(tilted, {tilted.cx, tilted.cy});
  ASSERT_TRUE(none.ok());
  EXPECT_LT(std::abs(none.value()[0][0] - 1.0) + std::abs(none.value()[1][1] - 1.0), 1e-15);
  const auto bad = tiltFromZenithPixel(tilted, {5000.0, 5000.0});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("outside the image circle"), std::string::npos);
}

TEST(Lens, NeverNaN) {
  const FisheyeLens lens = kbLens({-0.02, 0.003, -0.0005, 0.00002});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(lens.project({0, 0, 0}).has_value());
  EXPECT_FALSE(lens.project({nan, 0, 1}).has_value());
  EXPECT_FALSE(lens.project({inf, 0, 1}).has_value());
  EXPECT_FALSE(lens.project({0, 0, -1}).has_value());
  EXPECT_FALSE(lens.unproject({nan, 3}).has_value());
  EXPECT_FALSE(lens.unproject({inf, 3}).has_value());
  EXPECT_FALSE(lens.undistortTheta(-0.1).has_value());
  // Directions need not be unit.
  const auto a = lens.project({0.0, 3.0, 3.0});
  const auto b = lens.project(glm::normalize(glm::dvec3(0.0, 3.0, 3.0)));
  ASSERT_TRUE(a && b);
  EXPECT_LT(glm::length(*a - *b), 1e-12);
}

class LensFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("ls_lens_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path write(const std::string& name, const std::string& text) const {
    const auto p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }

  // A good file, as text, with one line replaced or dropped.
  static std::string goodText(const std::string& replaceKey = "", const std::string& with = "") {
    const std::vector<std::pair<std::string, std::string>> fields = {
        {"model", "model: kannala_brandt\n"},
        {"width", "width: 1024\n"},
        {"height", "height: 1024\n"},
        {"K", "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 320., 0., 511.5, 0., "
              "320., 511.5, 0., 0., 1. ]\n"},
        {"D", "D: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ -0.01, 0.001, 0., 0. ]\n"},
        {"max_theta_deg", "max_theta_deg: 92.5\n"},
        {"camera_to_world", "camera_to_world: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   "
                            "data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n"}};
    std::string text = "%YAML:1.0\n---\n";
    for (const auto& [key, line] : fields) text += key == replaceKey ? with : line;
    return text;
  }

  std::filesystem::path dir_;
};

TEST_F(LensFile, RoundTrip) {
  FisheyeLens lens = kbLens({-0.0213, 0.00317, -0.000512, 0.0000234}, 93.25);
  lens.width = 1280;
  lens.height = 960;
  lens.cameraToWorld = rotation({0.2, 1.0, -0.3}, 0.21);
  const auto path = dir_ / "lens.yaml";
  const Status w = writeLens(path, lens);
  ASSERT_TRUE(w.ok()) << w.error();
  const Result<FisheyeLens> r = readLens(path);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->width, 1280);
  EXPECT_EQ(r->height, 960);
  EXPECT_NEAR(r->fx, lens.fx, 1e-12);
  EXPECT_NEAR(r->fy, lens.fy, 1e-12);
  EXPECT_NEAR(r->cx, lens.cx, 1e-12);
  EXPECT_NEAR(r->cy, lens.cy, 1e-12);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(r->k[i], lens.k[i], 1e-15);
  EXPECT_NEAR(r->maxThetaRad, lens.maxThetaRad, 1e-14);
  for (int col = 0; col < 3; ++col) {
    for (int row = 0; row < 3; ++row) {
      EXPECT_NEAR(r->cameraToWorld[col][row], lens.cameraToWorld[col][row], 1e-15);
    }
  }
  // The file holds OpenCV's principal point (pixel centres at integers) and the model name.
  cv::FileStorage fs(path.string(), cv::FileStorage::READ);
  cv::Mat k;
  fs["K"] >> k;
  EXPECT_NEAR(k.at<double>(0, 2), lens.cx - 0.5, 1e-12);
  EXPECT_EQ(static_cast<std::string>(fs["model"]), "kannala_brandt");

  const FisheyeLens eq = FisheyeLens::equidistant(1024, 1024, 512.0, 512.0, 500.0, 185.0);
  ASSERT_TRUE(writeLens(dir_ / "eq.yaml", eq).ok());
  cv::FileStorage fs2((dir_ / "eq.yaml").string(), cv::FileStorage::READ);
  EXPECT_EQ(static_cast<std::string>(fs2["model"]), "equidistant");
  const auto eqBack = readLens(dir_ / "eq.yaml");
  ASSERT_TRUE(eqBack.ok()) << eqBack.error();
  EXPECT_NEAR(eqBack->maxThetaRad, eq.maxThetaRad, 1e-14);
}

TEST_F(LensFile, GoodTextParsesAndCameraToWorldIsOptional) {
  const auto r = readLens(write("good.yaml", goodText()));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->cx, 512.0, 1e-12);
  EXPECT_NEAR(r->k[0], -0.01, 1e-15);
  const auto noTilt = readLens(write("notilt.yaml", goodText("camera_to_world", "")));
  ASSERT_TRUE(noTilt.ok()) << noTilt.error();
  EXPECT_EQ(noTilt->cameraToWorld, glm::dmat3(1.0));
  // D written as a row (1x4) is accepted too.
  const auto row = readLens(write("row.yaml", goodText("D", "D: !!opencv-matrix\n   rows: 1\n   cols: 4\n   "
                                                         "dt: d\n   data: [ -0.01, 0.001, 0., 0. ]\n")));
  ASSERT_TRUE(row.ok()) << row.error();
}

// Each bad file gives a one-line error that names the file and says what is wrong.
void expectError(const Result<FisheyeLens>& r, const std::string& file, const std::string& what) {
  ASSERT_FALSE(r.ok()) << "accepted a bad lens file " << file;
  EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
  EXPECT_NE(r.error().find(file), std::string::npos) << r.error();
  EXPECT_NE(r.error().find(what), std::string::npos) << "'" << r.error() << "' lacks '" << what << "'";
}

TEST_F(LensFile, MissingAndUnparsableFiles) {
  expectError(readLens(dir_ / "absent.yaml"), "absent.yaml", "no such lens file");
  expectError(readLens(dir_), dir_.filename().string(), "not a regular file");
  expectError(readLens(write("garbage.yaml", "%YAML:1.0\n---\nK: [1, 2\n  ]]: {{\n")), "garbage.yaml",
              "garbage.yaml:");
  expectError(readLens(write("empty.yaml", "")), "empty.yaml", "empty lens file");
  expectError(readLens(write("binary.yaml", std::string("\x89PNG\r\n\x1a\n\0\0\0", 11))), "binary.yaml",
              "binary.yaml:");
}

TEST_F(LensFile, MissingFields) {
  for (const char* key : {"width", "height", "K", "D", "max_theta_deg"}) {
    const std::string file = std::string("no_") + key + ".yaml";
    expectError(readLens(write(file, goodText(key, ""))), file, std::string("missing field '") + key + "'");
  }
}

TEST_F(LensFile, WrongTypesAndImpossibleValues) {
  struct Case {
    const char* key;
    const char* line;
    const char* what;
  };
  const std::vector<Case> cases = {
      {"model", "model: pinhole\n", "unknown model"},
      {"width", "width: wide\n", "'width' is not an integer"},
      {"width", "width: 0\n", "sensor size"},
      {"height", "height: -5\n", "sensor size"},
      {"K", "K: 320\n", "'K' is not an opencv-matrix"},
      {"K", "K: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1. ]\n", "3x3"},
      {"K", "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ -320., 0., 511.5, 0., 320., 511.5, 0., 0., 1. ]\n",
       "focal lengths"},
      {"K", "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ .nan, 0., 511.5, 0., 320., 511.5, 0., 0., 1. ]\n",
       "focal lengths"},
      {"K", "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 320., 0., .inf, 0., 320., 511.5, 0., 0., 1. ]\n",
       "principal point"},
      {"K", "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 320., 0.5, 511.5, 0., 320., 511.5, 0., 0., 1. ]\n",
       "skew"},
      {"K", "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 320., 0., 511.5, 0., 320., 511.5, 0., 0., 2. ]\n",
       "K must be"},
      {"D", "D: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n", "4x1"},
      {"D", "D: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ .nan, 0., 0., 0. ]\n", "finite"},
      {"D", "D: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n   data: [ -0.5, 0., 0., 0. ]\n", "folds over"},
      {"model", "model: equidistant\n", "must have D = 0"},
      {"max_theta_deg", "max_theta_deg: 200\n", "max_theta_deg"},
      {"max_theta_deg", "max_theta_deg: 0\n", "max_theta_deg"},
      {"max_theta_deg", "max_theta_deg: .nan\n", "max_theta_deg"},
      {"max_theta_deg", "max_theta_deg: ninety\n", "'max_theta_deg' is not a number"},
      {"camera_to_world",
       "camera_to_world: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0.1, 0., 0., 1., 0., 0., 0., 1. ]\n",
       "not a rotation"},
      {"camera_to_world",
       "camera_to_world: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 2., 0., 0., 0., 2., 0., 0., 0., 2. ]\n",
       "not a rotation"},
      {"camera_to_world",
       "camera_to_world: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., -1. ]\n",
       "reflection"},
      {"camera_to_world",
       "camera_to_world: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ .nan, 0., 0., 0., 1., 0., 0., 0., 1. ]\n",
       "not finite"},
  };
  int n = 0;
  for (const Case& c : cases) {
    const std::string file = "bad" + std::to_string(n++) + ".yaml";
    expectError(readLens(write(file, goodText(c.key, c.line))), file, c.what);
  }
}

TEST_F(LensFile, WriteRefusesInvalidLensAndUnwritablePath) {
  FisheyeLens lens = kbLens({0.0, 0.0, 0.0, 0.0});
  lens.fx = 0.0;
  const Status s = writeLens(dir_ / "bad.yaml", lens);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("focal lengths"), std::string::npos) << s.error();
  const Status u = writeLens(dir_ / "no" / "such" / "dir" / "lens.yaml", kbLens({0.0, 0.0, 0.0, 0.0}));
  ASSERT_FALSE(u.ok());
  EXPECT_EQ(u.error().find('\n'), std::string::npos) << u.error();
  EXPECT_NE(u.error().find("does not exist"), std::string::npos) << u.error();
}

}  // namespace
}  // namespace ls::capture
