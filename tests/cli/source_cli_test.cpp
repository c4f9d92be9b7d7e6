// sample --source: the capture pipeline from the command line, live synthetic camera and a
// recorded synthetic sequence read back through files:, lens.yaml and response.yaml.
#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/cli_util.h"

namespace ls {
namespace {

namespace fs = std::filesystem;
using test::run;

const std::string kPark = std::string(LS_DATA_DIR) + "/hdri/park.exr";

double frameLuminance(const nlohmann::json& frame) {
  double y = 0.0;
  for (const auto& l : frame["lights"]) {
    y += 0.2126 * l["rgb"][0].get<double>() + 0.7152 * l["rgb"][1].get<double>() +
         0.0722 * l["rgb"][2].get<double>();
  }
  return y;
}

TEST(SourceCli, SynthCameraThroughThePipeline) {
  const auto r = run("lightstream-server sample --source synth:" + kPark +
                     " --frames 3 --lights 16 --animation rotate");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["frames"].size(), 3u);
  EXPECT_NE(r.err.find("3 frames calibrated, 0 skipped"), std::string::npos) << r.err;
  // Park's luminous power through the camera equals the map's (2.69, see sample on the map).
  const auto direct = run("lightstream-server sample " + kPark + " --lights 16");
  const nlohmann::json d = nlohmann::json::parse(direct.out);
  const double expected = frameLuminance(d);
  EXPECT_NEAR(frameLuminance(j["frames"][0]), expected, 0.01 * expected);
}

TEST(SourceCli, RecordedSynthSequenceReadsBackThroughFiles) {
  const fs::path dir = test::tempDir() / "synth-seq";
  const auto w = run("lightstream-server synth " + kPark + " --frames 3 --size 256x256 --out " +
                     dir.string());
  ASSERT_EQ(w.status, 0) << w.err;
  std::string cmd = "lightstream-server sample --source 'files:";
  cmd.append((dir / "frame_*.png").string())
      .append("' --lens ")
      .append((dir / "lens.yaml").string())
      .append(" --response ")
      .append((dir / "response.yaml").string())
      .append(" --lights 16");
  const auto r = run(cmd);
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["frames"].size(), 3u);
  const nlohmann::json d =
      nlohmann::json::parse(run("lightstream-server sample " + kPark + " --lights 16").out);
  const double expected = frameLuminance(d);
  // A 256 x 256 sensor: rim pixels cost a little of the power (see synth_camera.h).
  EXPECT_NEAR(frameLuminance(j["frames"][2]), expected, 0.02 * expected);
}

// synth --exposure-steps writes frames.csv beside the images; sample --source files: reads it
// and divides every frame by its exposure: the light power stays constant within 0.3% (noise;
// see tests/capture/exposure_test.cpp), where the x0.25 step alone would be -75%.
TEST(SourceCli, ExposureStepsInFramesCsvKeepTheLightPowerConstant) {
  const fs::path dir = test::tempDir() / "synth-steps";
  const auto w = run("lightstream-server synth " + kPark + " --frames 4 --size 256x256 --out " +
                     dir.string() + " --exposure-steps 2:0.25");
  ASSERT_EQ(w.status, 0) << w.err;
  const auto r = run("lightstream-server sample --source 'files:" + (dir / "frame_*.png").string() +
                     "' --lens " + (dir / "lens.yaml").string() + " --response " +
                     (dir / "response.yaml").string() + " --lights 16 --filter none");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["frames"].size(), 4u);
  const double first = frameLuminance(j["frames"][0]);
  for (std::size_t k = 1; k < 4; ++k) {
    EXPECT_NEAR(frameLuminance(j["frames"][k]) / first, 1.0, 0.003) << "frame " << k;
  }
}

// A 16-bit PNG holds sensor codes, not radiance: without --response it is refused (it used to
// be read as radiance, ~1200x the power, exit 0).
TEST(SourceCli, CodesWithoutAResponseAreRefused) {
  const fs::path dir = test::tempDir() / "synth-noresponse";
  ASSERT_EQ(run("lightstream-server synth " + kPark + " --frames 1 --size 128x128 --out " +
                dir.string())
                .status,
            0);
  const auto r = run("lightstream-server sample --source 'files:" + (dir / "frame_*.png").string() +
                     "' --lens " + (dir / "lens.yaml").string() + " --lights 16");
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_TRUE(r.out.empty()) << r.out;
  const std::string last = r.err.substr(r.err.rfind('\n', r.err.size() - 2) + 1);
  EXPECT_NE(last.find("--response"), std::string::npos) << r.err;
  EXPECT_NE(last.find("codes"), std::string::npos) << r.err;
}

// --response with float frames (EXR): the frames are radiance already; the response is not
// applied, and a warning says so.
TEST(SourceCli, AResponseWithFloatFramesIsWarnedAbout) {
  const fs::path dir = test::tempDir() / "float-frames";
  ASSERT_EQ(run("lightstream-server synth " + kPark + " --frames 1 --size 128x128 --out " +
                dir.string())
                .status,
            0);
  cv::Mat sky(128, 128, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  ASSERT_TRUE(cv::imwrite((dir / "sky_0.exr").string(), sky));
  const auto r = run("lightstream-server sample --source 'files:" + (dir / "sky_*.exr").string() +
                     "' --lens " + (dir / "lens.yaml").string() + " --response " +
                     (dir / "response.yaml").string() + " --lights 16");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("is not applied to float frames"), std::string::npos) << r.err;
  // Without --response: no warning, the same lights.
  const auto plain = run("lightstream-server sample --source 'files:" +
                         (dir / "sky_*.exr").string() + "' --lens " +
                         (dir / "lens.yaml").string() + " --lights 16");
  ASSERT_EQ(plain.status, 0) << plain.err;
  EXPECT_EQ(plain.err.find("not applied"), std::string::npos) << plain.err;
  EXPECT_EQ(plain.out, r.out);
}

TEST(SourceCli, BadSourcesAndCalibrationFilesGiveOneLine) {
  const fs::path bad = test::tempDir() / "bad-lens.yaml";
  { std::FILE* f = std::fopen(bad.c_str(), "w"); std::fputs("%YAML:1.0\nK: [1, 2\n", f); std::fclose(f); }
  const std::string cases[] = {
      "sample --source nothing:here",
      "sample --source synth:/no/such/map.exr",
      "sample --source synth:" + kPark + " --lens " + bad.string(),
      "sample --source synth:" + kPark + " --response /no/response.yaml",
      "sample --source 'files:/no/such/*.png' --lens " + bad.string(),
      "sample --source synth:" + kPark + " " + kPark,
      "sample",
  };
  for (const std::string& c : cases) {
    const auto r = run("lightstream-server " + c);
    EXPECT_NE(r.status, 0) << c;
    EXPECT_EQ(test::lineCount(r.err), 1) << c << ": " << r.err;
  }
}

}  // namespace
}  // namespace ls
