// lightstream-server sample as a user runs it: good maps, bad files, extreme pixels.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/cli_util.h"

namespace ls {
namespace {

using test::run;
using test::tempDir;

const std::string kPark = std::string(LS_DATA_DIR) + "/hdri/park.exr";

// Parses a light list and checks the invariants every output must have.
nlohmann::json checkedLights(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text);  // throws (fails the test) on bad JSON
  EXPECT_TRUE(j.contains("lights"));
  for (const auto& l : j["lights"]) {
    double len2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double d = l["direction"][k].get<double>();
      const double c = l["rgb"][k].get<double>();
      EXPECT_TRUE(std::isfinite(d));
      EXPECT_TRUE(std::isfinite(c));
      EXPECT_GE(c, 0.0);
      len2 += d * d;
    }
    EXPECT_NEAR(len2, 1.0, 1e-5);
  }
  return j;
}

std::string writeExr(const std::string& name, const cv::Mat& m) {
  const std::string path = (tempDir() / name).string();
  EXPECT_TRUE(cv::imwrite(path, m));
  return path;
}

TEST(SampleCli, HelpListsTheOptions) {
  const auto r = run("lightstream-server sample --help");
  EXPECT_EQ(r.status, 0);
  for (const char* opt : {"--lights", "--method", "--pattern", "--polar", "--json", "--preview",
                          "--target-error", "--metric", "--weights", "--cell-direction"}) {
    EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
  }
}

// The default is cell weights (issue 11): 72 lights whose powers differ and sum to the map's
// power, and the frame's SH L2 beside them; the "Y" the summary states is that sum.
TEST(SampleCli, ParkGivesSeventyTwoCellLightsWhoseSumIsThePowerAndTheSh) {
  const auto r = run("lightstream-server sample " + kPark);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = checkedLights(r.out);
  ASSERT_EQ(j["lights"].size(), 72u);
  double sumY = 0.0, minY = INFINITY, maxY = 0.0;
  for (const auto& l : j["lights"]) {
    const double y = 0.2126 * l["rgb"][0].get<double>() + 0.7152 * l["rgb"][1].get<double>() +
                     0.0722 * l["rgb"][2].get<double>();
    sumY += y;
    minY = std::min(minY, y);
    maxY = std::max(maxY, y);
  }
  EXPECT_GT(maxY, 3.0 * minY);  // cells differ in power, unlike the equal-power list (below)
  const auto at = r.err.find(") Y ");
  ASSERT_NE(at, std::string::npos) << r.err;
  EXPECT_NEAR(sumY, std::stod(r.err.substr(at + 4)), 1e-5 * sumY) << r.err;
  EXPECT_NE(r.err.find("cells weights"), std::string::npos) << r.err;
  ASSERT_TRUE(j.contains("sh"));
  ASSERT_EQ(j["sh"].size(), 9u);
  for (const auto& c : j["sh"]) ASSERT_EQ(c.size(), 3u);
  // L00 = integral of L Y00 over the hemisphere = Phi / (2 sqrt(pi)) per channel.
  const double l00 = 0.2126 * j["sh"][0][0].get<double>() + 0.7152 * j["sh"][0][1].get<double>() +
                     0.0722 * j["sh"][0][2].get<double>();
  EXPECT_NEAR(l00, sumY * 0.5 / std::sqrt(M_PI), 1e-4 * l00);
}

TEST(SampleCli, ParkGivesSeventyTwoEqualLightsWhoseSumIsThePower) {
  const auto r = run("lightstream-server sample " + kPark + " --weights equal");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = checkedLights(r.out);
  ASSERT_EQ(j["lights"].size(), 72u);
  // Equal luminance per light (the paper's choice).
  double first = -1.0;
  for (const auto& l : j["lights"]) {
    const double y = 0.2126 * l["rgb"][0].get<double>() + 0.7152 * l["rgb"][1].get<double>() +
                     0.0722 * l["rgb"][2].get<double>();
    if (first < 0.0) first = y;
    EXPECT_NEAR(y, first, 1e-4 * first);
  }
  EXPECT_NE(r.err.find("72 lights"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("sanitised"), std::string::npos) << "park.exr has negative pixels";
}

TEST(SampleCli, EveryMethodAndPatternRuns) {
  for (const char* method : {"havran", "standard", "median-cut"}) {
    for (const char* pattern : {"halton", "halton-relaxed", "sobol"}) {
      const auto r = run(std::string("lightstream-server sample ") + kPark + " --lights 16 --method " +
                         method + " --pattern " + pattern);
      ASSERT_EQ(r.status, 0) << method << " " << pattern << ": " << r.err;
      EXPECT_EQ(checkedLights(r.out)["lights"].size(), 16u) << method << " " << pattern;
    }
  }
}

TEST(SampleCli, JsonFileAndPreview) {
  const std::string json = (tempDir() / "park.json").string();
  const std::string png = (tempDir() / "park.png").string();
  const auto r = run("lightstream-server sample " + kPark + " --lights 24 --json " + json +
                     " --preview " + png);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(checkedLights(test::readFile(json))["lights"].size(), 24u);
  const cv::Mat preview = cv::imread(png, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(preview.empty());
  EXPECT_EQ(preview.cols, preview.rows);
}

TEST(SampleCli, BadInputGivesOneLineAndNonZeroExit) {
  const std::string text = (tempDir() / "not-an-image.exr").string();
  { std::FILE* f = std::fopen(text.c_str(), "w"); std::fputs("hello", f); std::fclose(f); }
  const std::string grey = (tempDir() / "grey.png").string();
  cv::imwrite(grey, cv::Mat(16, 32, CV_8UC1, cv::Scalar(128)));
  // (2-channel files are covered by tests/io/image_io_test.cpp: OpenCV cannot write them.)
  const std::string cases[] = {
      "sample /no/such/map.exr",
      "sample " + text,
      "sample " + grey,
      "sample " + kPark + " --method nope",
      "sample " + kPark + " --pattern nope",
      "sample " + kPark + " --weights nope",
      "sample " + kPark + " --cell-direction nope",
      "sample " + kPark + " --polar 0x90",
      "sample " + kPark + " --polar abc",
      "sample " + kPark + " --lights -3",
      "sample " + kPark + " --target-error -1",
      "sample " + kPark + " --json /no/such/dir/x.json",
  };
  for (const std::string& c : cases) {
    const auto r = run("lightstream-server " + c);
    EXPECT_NE(r.status, 0) << c;
    EXPECT_GE(test::lineCount(r.err), 1) << c;
    EXPECT_LE(test::lineCount(r.err), 2) << c << ": " << r.err;  // the error (+ CLI11's hint)
    EXPECT_TRUE(r.out.empty()) << c;
  }
}

TEST(SampleCli, NanInfNegativePixelsAreSanitisedAndReported) {
  cv::Mat m(64, 128, CV_32FC3, cv::Scalar(1.0f, 1.0f, 1.0f));
  m.at<cv::Vec3f>(3, 5) = {std::numeric_limits<float>::quiet_NaN(), 1.0f, 1.0f};
  m.at<cv::Vec3f>(4, 6) = {std::numeric_limits<float>::infinity(), 1.0f, 1.0f};
  m.at<cv::Vec3f>(5, 7) = {-std::numeric_limits<float>::infinity(), -2.0f, 1.0f};
  const std::string path = writeExr("bad-pixels.exr", m);
  const auto r = run("lightstream-server sample " + path + " --lights 64");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(checkedLights(r.out)["lights"].size(), 64u);
  EXPECT_NE(r.err.find("1 NaN"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2 infinite"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 negative"), std::string::npos) << r.err;
}

TEST(SampleCli, BlackMapGivesZeroPowerLights) {
  const std::string path = writeExr("black.exr", cv::Mat(64, 128, CV_32FC3, cv::Scalar(0, 0, 0)));
  for (const char* method : {"havran", "standard", "median-cut"}) {
    const auto r = run("lightstream-server sample " + path + " --method " + method);
    ASSERT_EQ(r.status, 0) << r.err;
    const nlohmann::json j = checkedLights(r.out);
    for (const auto& l : j["lights"]) {
      for (int k = 0; k < 3; ++k) EXPECT_EQ(l["rgb"][k].get<double>(), 0.0);
    }
  }
}

// Issue 23's vocabulary: a light count is N >= 1; 0 (once an empty list) and negatives are
// refused with a reason, before any map is read.
TEST(SampleCli, ZeroOrNegativeLightsAreRefused) {
  for (const char* n : {"0", "-5", "abc"}) {
    const auto r = run("lightstream-server sample " + kPark + " --lights " + n);
    EXPECT_NE(r.status, 0) << n;
    EXPECT_TRUE(r.out.empty()) << n;
    EXPECT_NE(r.err.find("--lights"), std::string::npos) << n << ": " << r.err;
  }
}

// An 8-bit picture is no radiance: refused in one line naming the file and its depth.
TEST(SampleCli, EightBitImageIsRefused) {
  const std::string png = (tempDir() / "picture.png").string();
  cv::imwrite(png, cv::Mat(37, 100, CV_8UC3, cv::Scalar(50, 100, 200)));
  const auto r = run("lightstream-server sample " + png);
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_EQ(test::lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(png + ": 8-bit image"), std::string::npos) << r.err;
}

TEST(SampleCli, PolarSizedFileIsReadAsPolarMap) {
  const std::string path =
      writeExr("polar.exr", cv::Mat(90, 360, CV_32FC3, cv::Scalar(0.5f, 1.0f, 2.0f)));
  const auto r = run("lightstream-server sample " + path + " --lights 8");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("read as polar map"), std::string::npos) << r.err;
  // Uniform radiance (B, G, R) = (0.5, 1, 2) over the hemisphere: Sum rgb = 2 pi L.
  const nlohmann::json j = checkedLights(r.out);
  double sumR = 0.0;
  for (const auto& l : j["lights"]) sumR += l["rgb"][0].get<double>();
  EXPECT_NEAR(sumR, 2.0 * M_PI * 2.0, 1e-4 * 4.0 * M_PI);
}

// --target-error as a user runs it: the count the search chose is the count written, and the
// error it reports meets the target. That the choice is minimal (every smaller Halton-friendly
// count misses the target, for both metrics and an unreachable target) is tested in the core:
// tests/core/light_count_test.cpp (chooseLightCount), without spawning a process per count.
TEST(SampleCli, TargetErrorWritesTheChosenCount) {
  const double target = 0.05;
  const auto r = run("lightstream-server sample " + kPark + " --target-error 0.05");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto at = r.err.find("reached with N = ");
  ASSERT_NE(at, std::string::npos) << r.err;
  const int n = std::stoi(r.err.substr(at + 17));
  const auto e = r.err.find("(error ", at);  // "... reached with N = n (error x)"
  ASSERT_NE(e, std::string::npos) << r.err;
  EXPECT_LE(std::stod(r.err.substr(e + 7)), target) << r.err;
  EXPECT_EQ(checkedLights(r.out)["lights"].size(), static_cast<std::size_t>(n));
  // Equal power needs more lights for the same target (says which N misses it, and why).
  const auto e2 =
      run("lightstream-server sample " + kPark + " --target-error 0.05 --weights equal");
  ASSERT_EQ(e2.status, 0) << e2.err;
  const auto at2 = e2.err.find("reached with N = ");
  ASSERT_NE(at2, std::string::npos) << e2.err;
  EXPECT_GT(std::stoi(e2.err.substr(at2 + 17)), n) << r.err << e2.err;
  EXPECT_NE(e2.err.find("misses it"), std::string::npos) << e2.err;
}

}  // namespace
}  // namespace ls
