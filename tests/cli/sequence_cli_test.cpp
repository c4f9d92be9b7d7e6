// lightstream-server sample on sequences: alignment of the filtered output with its input,
// the stated delay, and every way of naming a sequence (files, folder, glob, video).
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "cli/cli_util.h"

namespace ls {
namespace {

namespace fs = std::filesystem;
using test::run;

fs::path makeDir(const std::string& name) {
  const fs::path d = test::tempDir() / name;
  fs::create_directories(d);
  return d;
}

// A constant map of radiance v (all channels) as a 64x32 equirect EXR.
std::string constantMap(const fs::path& dir, const std::string& name, float v) {
  const std::string path = (dir / name).string();
  EXPECT_TRUE(cv::imwrite(path, cv::Mat(32, 64, CV_32FC3, cv::Scalar(v, v, v))));
  return path;
}

double framePower(const nlohmann::json& frame) {
  double y = 0.0;
  for (const auto& l : frame["lights"]) {
    y += 0.2126 * l["rgb"][0].get<double>() + 0.7152 * l["rgb"][1].get<double>() +
         0.0722 * l["rgb"][2].get<double>();
  }
  return y;
}

nlohmann::json runSequence(const std::string& args) {
  const auto r = run("lightstream-server sample " + args);
  EXPECT_EQ(r.status, 0) << r.err;
  if (r.status != 0) return {};
  return nlohmann::json::parse(r.out);
}

TEST(SequenceCli, ConstantSequenceEqualsTheSingleFrame) {
  const fs::path dir = makeDir("constant");
  const std::string park = std::string(LS_DATA_DIR) + "/hdri/park.exr";
  std::string inputs;
  for (int k = 0; k < 5; ++k) {
    const fs::path p = dir / ("f" + std::to_string(k) + ".exr");
    fs::copy_file(park, p, fs::copy_options::overwrite_existing);
    inputs += " " + p.string();
  }
  const nlohmann::json single = nlohmann::json::parse(
      run("lightstream-server sample " + park + " --lights 16").out);
  const nlohmann::json seq = runSequence(inputs + " --lights 16");
  ASSERT_EQ(seq["frames"].size(), 5u);
  EXPECT_EQ(seq["meta"]["filter_delay_frames"].get<double>(), 4.0);
  EXPECT_NEAR(seq["meta"]["filter_delay_ms"].get<double>(), 4000.0 / 21.0, 1e-6);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(seq["frames"][k]["index"].get<int>(), static_cast<int>(k));
    const auto& lights = seq["frames"][k]["lights"];
    ASSERT_EQ(lights.size(), 16u);
    for (std::size_t i = 0; i < 16; ++i) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(lights[i]["direction"][c].get<double>(),
                    single["lights"][i]["direction"][c].get<double>(), 1e-5);
        const double ref = single["lights"][i]["rgb"][c].get<double>();
        EXPECT_NEAR(lights[i]["rgb"][c].get<double>(), ref, 1e-4 * ref + 1e-9);
      }
    }
  }
}

// A power step between frames 5 and 6: with the output aligned by the FIR's delay, the step's
// midpoint falls between entries 5 and 6, and both ends show the input's power.
TEST(SequenceCli, FirOutputIsAlignedWithItsInput) {
  const fs::path dir = makeDir("step");
  for (int k = 0; k < 12; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "f%02d.exr", k);
    constantMap(dir, name, k < 6 ? 1.0f : 3.0f);
  }
  const nlohmann::json seq = runSequence(dir.string() + " --lights 8 --filter fir");
  ASSERT_EQ(seq["frames"].size(), 12u);
  const double pa = 2.0 * M_PI * 1.0, pb = 2.0 * M_PI * 3.0;
  EXPECT_NEAR(framePower(seq["frames"][0]), pa, 1e-4 * pa);
  EXPECT_NEAR(framePower(seq["frames"][11]), pb, 1e-4 * pb);
  const double p5 = framePower(seq["frames"][5]), p6 = framePower(seq["frames"][6]);
  EXPECT_LT(p5, 0.5 * (pa + pb));
  EXPECT_GT(p6, 0.5 * (pa + pb));
  EXPECT_NEAR(0.5 * (p5 + p6), 0.5 * (pa + pb), 1e-4 * pb);  // symmetric taps
  // Unfiltered, the step is sharp.
  const nlohmann::json raw = runSequence(dir.string() + " --lights 8 --filter none");
  EXPECT_EQ(raw["meta"]["filter_delay_frames"].get<double>(), 0.0);
  EXPECT_NEAR(framePower(raw["frames"][5]), pa, 1e-4 * pa);
  EXPECT_NEAR(framePower(raw["frames"][6]), pb, 1e-4 * pb);
  // The IIR states its (small) delay and keeps every frame.
  const nlohmann::json iir = runSequence(dir.string() + " --lights 8 --filter iir");
  ASSERT_EQ(iir["frames"].size(), 12u);
  EXPECT_GT(iir["meta"]["filter_delay_ms"].get<double>(), 0.0);
  EXPECT_LT(iir["meta"]["filter_delay_ms"].get<double>(), 100.0);
}

TEST(SequenceCli, GlobFolderAndFrameLimit) {
  const fs::path dir = makeDir("glob");
  for (int k = 0; k < 4; ++k) {
    constantMap(dir, "m" + std::to_string(k) + ".exr", 1.0f + static_cast<float>(k));
  }
  constantMap(dir, "other.exr", 9.0f);
  std::string quoted(1, '\'');
  quoted.append((dir / "m*.exr").string()).append("' --lights 4");
  const nlohmann::json g = runSequence(quoted);
  EXPECT_EQ(g["frames"].size(), 4u);
  const nlohmann::json f = runSequence(dir.string() + " --lights 4");
  EXPECT_EQ(f["frames"].size(), 5u);
  const nlohmann::json limited = runSequence(dir.string() + " --lights 4 --frames 2");
  EXPECT_EQ(limited["frames"].size(), 2u);
}

TEST(SequenceCli, VideoFileIsASequence) {
  const fs::path path = test::tempDir() / "sky.avi";
  {
    cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 21.0,
                           cv::Size(64, 32));
    ASSERT_TRUE(writer.isOpened());
    for (int k = 0; k < 7; ++k) {
      writer.write(cv::Mat(32, 64, CV_8UC3, cv::Scalar(100 + 10 * k, 120, 140)));
    }
  }
  const nlohmann::json seq = runSequence(path.string() + " --lights 8");
  EXPECT_EQ(seq["frames"].size(), 7u);
  for (const auto& frame : seq["frames"]) EXPECT_GT(framePower(frame), 0.0);
}

TEST(SequenceCli, BadSequenceInput) {
  const fs::path empty = makeDir("empty");
  const std::string park = std::string(LS_DATA_DIR) + "/hdri/park.exr";
  std::vector<std::string> cases{"'/no/such/*.exr'", empty.string()};
  cases.push_back(park);
  cases.back().append(" ").append(park).append(" --filter bogus");
  cases.push_back(park);
  cases.back().append(" --fps 0");
  for (const std::string& args : cases) {
    const auto r = run("lightstream-server sample " + args);
    EXPECT_NE(r.status, 0) << args;
    EXPECT_EQ(test::lineCount(r.err), 1) << args << ": " << r.err;
  }
}

}  // namespace
}  // namespace ls
