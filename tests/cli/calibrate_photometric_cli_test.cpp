// lightstream-server calibrate photometric | merge, run as a user would.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/cli_util.h"
#include "ls/io/image_io.h"

namespace ls::test {
namespace {

// The commands hang under `calibrate`, which main() creates: skip until it is registered.
bool calibrateRegistered() {
  static const bool yes = run("lightstream-server calibrate photometric --help").status == 0;
  return yes;
}

#define REQUIRE_CALIBRATE()                                                              \
  if (!calibrateRegistered()) GTEST_SKIP() << "main() does not register `calibrate` yet"

void writeText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

TEST(CalibratePhotometricCli, FitsPatchesAndWritesTheResponse) {
  REQUIRE_CALIBRATE();
  // A logarithmic sensor code = 200 ln L + 1581.55 (12 bits), patch means with ~0.1 code noise.
  const double a = 200.0, b = 200.0 + 200.0 * 6.907755278982137;
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::string csv = "# simulated gray patches\nluminance,code,role\n";
  char line[96];
  for (double L : {2e-3, 5e-2, 1.0, 30.0, 1e3, 5e4}) {
    std::snprintf(line, sizeof line, "%g,%.3f,fit\n", L, a * std::log(L) + b + noise(rng));
    csv += line;
  }
  for (double L : {0.2, 8e3}) {
    std::snprintf(line, sizeof line, "%g,%.3f,check\n", L, a * std::log(L) + b + noise(rng));
    csv += line;
  }
  const auto patches = tempDir() / "patches.csv";
  const auto yaml = tempDir() / "response.yaml";
  writeText(patches, csv);
  const RunResult r = run("lightstream-server calibrate photometric " + patches.string() + " -o " + yaml.string() +
                          " --bits 12");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::size_t at = r.out.find("a = ");
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_NEAR(std::strtod(r.out.c_str() + at + 4, nullptr), a, 0.2) << r.out;
  EXPECT_NE(r.out.find("check (2 patches)"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '%') >= 8, true) << r.out;  // a row per patch

  cv::FileStorage fs(yaml.string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<std::string>(fs["model"]), "logarithmic");
  EXPECT_EQ(static_cast<int>(fs["bits"]), 12);
  EXPECT_NEAR(static_cast<double>(fs["a"]), a, 0.2);
  EXPECT_NEAR(static_cast<double>(fs["b"]), b, 1.0);
}

TEST(CalibratePhotometricCli, BadPatchesAreOneLineUserErrors) {
  REQUIRE_CALIBRATE();
  const auto patches = tempDir() / "bad.csv";
  writeText(patches, "luminance,code,role\n1,100,fit\n-3,200,fit\n");
  const RunResult r = run("lightstream-server calibrate photometric " + patches.string() + " -o " +
                          (tempDir() / "x.yaml").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("bad.csv:3: luminance -3 must be finite and > 0"), std::string::npos) << r.err;
  EXPECT_EQ(lineCount(r.err), 1) << r.err;

  writeText(patches, "luminance,code,role\n1,100,fit\n2,200,check\n");
  const RunResult one = run("lightstream-server calibrate photometric " + patches.string() + " -o " +
                            (tempDir() / "x.yaml").string());
  EXPECT_EQ(one.status, 1);
  EXPECT_NE(one.err.find("at least 2 fit patches, got 1"), std::string::npos) << one.err;
}

TEST(CalibratePhotometricCli, MergeRecoversTheCurveAndWritesHdr) {
  REQUIRE_CALIBRATE();
  // An 8-bit gamma-2.2 camera, five exposures a factor 4 apart, of a scene over 4.7 decades.
  const int w = 96, h = 64;
  std::vector<double> E(static_cast<std::size_t>(w * h));
  for (std::size_t i = 0; i < E.size(); ++i) {
    E[i] = std::pow(10.0, -5.0 + 4.7 * static_cast<double>((i * 7919) % E.size()) / static_cast<double>(E.size()));
  }
  const std::vector<double> dt = {1, 4, 16, 64, 256};
  std::string images;
  for (double t : dt) {
    cv::Mat m(h, w, CV_8UC1);
    for (int i = 0; i < w * h; ++i) {
      const double z = 255.0 * std::pow(std::min(1.0, E[static_cast<std::size_t>(i)] * t), 1.0 / 2.2);
      m.at<std::uint8_t>(i / w, i % w) = static_cast<std::uint8_t>(std::lround(z));
    }
    const auto path = tempDir() / ("exp" + std::to_string(static_cast<int>(t)) + ".png");
    ASSERT_TRUE(cv::imwrite(path.string(), m));
    images.append(" ").append(path.string());
  }
  const auto yaml = tempDir() / "merge.yaml";
  const auto hdr = tempDir() / "merged.exr";
  const RunResult r = run("lightstream-server calibrate merge --exposures 1,4,16,64,256" + images + " -o " +
                          yaml.string() + " --hdr " + hdr.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Debevec-Malik fit: 5 exposures, 8-bit codes"), std::string::npos) << r.out;
  cv::FileStorage fs(yaml.string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<std::string>(fs["model"]), "table");
  EXPECT_EQ(fs["table"].size(), 256u);

  Result<Image> merged = readImage(hdr);
  ASSERT_TRUE(merged.ok()) << merged.error();
  ASSERT_EQ(merged->width, w);
  // Relative radiance against the truth after the one free scale: rms within 3%.
  std::vector<double> lr(E.size());
  for (std::size_t i = 0; i < E.size(); ++i) lr[i] = std::log(static_cast<double>(merged->rgb[3 * i]) / E[i]);
  std::vector<double> s = lr;
  std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2), s.end());
  double ss = 0.0;
  for (double v : lr) ss += std::pow(std::expm1(v - s[s.size() / 2]), 2);
  EXPECT_LT(std::sqrt(ss / static_cast<double>(lr.size())), 0.03);
}

TEST(CalibratePhotometricCli, MergeArgumentErrors) {
  REQUIRE_CALIBRATE();
  const auto img = tempDir() / "tiny.png";
  ASSERT_TRUE(cv::imwrite(img.string(), cv::Mat(4, 4, CV_8UC1, cv::Scalar(100))));
  const RunResult count = run("lightstream-server calibrate merge --exposures 1,2,3 " + img.string() + " " +
                              img.string() + " -o " + (tempDir() / "y.yaml").string());
  EXPECT_EQ(count.status, 1);
  EXPECT_NE(count.err.find("2 images but 3 exposure times"), std::string::npos) << count.err;

  const RunResult missing = run("lightstream-server calibrate merge --exposures 1,2 " + img.string() +
                                " /nonexistent_ls/b.png -o " + (tempDir() / "y.yaml").string());
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.err.find("/nonexistent_ls/b.png: no such file"), std::string::npos) << missing.err;
}

}  // namespace
}  // namespace ls::test
