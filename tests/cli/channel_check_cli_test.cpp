// lightstream-server sample and single-channel hot regions (ls/core/channel_check.h): a map whose
// sun has its power in one channel gets one warning line ("single-channel", the channel, the
// share of the map's power, the direction); the six bundled maps get none; a sequence warns once
// per appearance and counts the frames.
#include <cmath>
#include <regex>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cli/cli_util.h"

namespace ls {
namespace {

using test::run;
using test::tempDir;

// Lines of `text` containing `needle`.
int linesWith(const std::string& text, const std::string& needle) {
  int n = 0;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    if (text.substr(start, end - start).find(needle) != std::string::npos) ++n;
    start = end + 1;
  }
  return n;
}

// A 512 x 256 equirect sky with, when `channel` >= 0, a 6 x 6 pixel sun of that channel only
// (OpenCV's BGR order: channel 0 red is index 2) centred on pixel (307, 113): phi 216.0 deg,
// theta 79.5 deg.
std::string skyWithSun(const std::string& name, int channel) {
  cv::Mat m(256, 512, CV_32FC3, cv::Scalar(0.9f, 0.6f, 0.5f));  // B, G, R
  for (int y = 110; y < 116 && channel >= 0; ++y)
    for (int x = 304; x < 310; ++x) {
      cv::Vec3f& p = m.at<cv::Vec3f>(y, x);
      p = cv::Vec3f(0.0f, 0.0f, 0.0f);
      p[2 - channel] = 5000.0f;
    }
  const std::string path = (tempDir() / name).string();
  EXPECT_TRUE(cv::imwrite(path, m));
  return path;
}

TEST(ChannelCheckCli, SampleWarnsOnceAboutAOneChannelSun) {
  const char* names[] = {"red", "green", "blue"};
  for (int channel = 0; channel < 3; ++channel) {
    const std::string map = skyWithSun(std::string("sun-") + names[channel] + ".exr", channel);
    const auto r = run("lightstream-server sample " + map + " --lights 64 --json /dev/null");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(linesWith(r.err, "single-channel"), 1) << r.err;
    // "<map>: single-channel hot region (...): blue holds 100.0% of its core's power, 68.0% of
    // the map's power, direction phi 216.0 deg theta 79.5 deg ..."
    const std::regex line(std::string(names[channel]) +
                          R"( holds ([0-9.]+)% of its core's power, ([0-9.]+)% of the map's )"
                          R"(power, direction phi ([0-9.]+) deg theta ([0-9.]+) deg)");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(r.err, m, line)) << r.err;
    EXPECT_GT(std::stod(m[1]), 99.0);
    // The sun: 36 pixels of 5000 (1.5e-4 sr each) against a sky of 2.0 (r + g + b) over 2 pi sr:
    // about 68% of the map's power
    EXPECT_GT(std::stod(m[2]), 60.0);
    EXPECT_LT(std::stod(m[2]), 75.0);
    EXPECT_NEAR(std::stod(m[3]), 216.0, 1.0);
    EXPECT_NEAR(std::stod(m[4]), 79.5, 1.0);
  }
  // The same sky with no sun: nothing
  const auto r = run("lightstream-server sample " + skyWithSun("no-sun.exr", -1) +
                     " --lights 64 --json /dev/null");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(linesWith(r.err, "single-channel"), 0) << r.err;
}

TEST(ChannelCheckCli, NoBundledMapGetsTheWarning) {
  for (const char* name : {"apartment", "forest", "night", "park", "studio", "sunset"}) {
    const auto r = run("lightstream-server sample " + std::string(LS_DATA_DIR) + "/hdri/" + name +
                       ".exr --lights 64 --json /dev/null");
    ASSERT_EQ(r.status, 0) << name << ": " << r.err;
    EXPECT_EQ(linesWith(r.err, "single-channel"), 0) << name << ": " << r.err;
  }
}

TEST(ChannelCheckCli, ASequenceWarnsOncePerAppearanceAndCountsTheFrames) {
  const std::string blue = skyWithSun("seq-blue.exr", 2);
  const std::string clean = skyWithSun("seq-clean.exr", -1);
  // blue, blue, clean, blue: two appearances, one clearing, three frames
  const auto r = run("lightstream-server sample " + blue + " " + blue + " " + clean + " " + blue +
                     " --lights 16 --filter none --json /dev/null");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(linesWith(r.err, "single-channel hot region (clipped"), 2) << r.err;
  EXPECT_EQ(linesWith(r.err, "no single-channel hot region any more"), 1) << r.err;
  EXPECT_NE(r.err.find("3 of 4 frames had a single-channel hot region"), std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace ls
