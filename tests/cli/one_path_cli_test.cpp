// One code path: `sample`, `serve` (received by `listen`) and `bench` give the same lights for
// the same input and options, because all three run FrameProcessor.
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <map>
#include <regex>
#include <string>
#include <thread>

#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_util.h"

namespace ls {
namespace {

namespace fs = std::filesystem;
using test::run;


const fs::path& recording() {
  static const fs::path dir = [] {
    const fs::path d = test::tempDir() / "onepath-rec";
    const auto r = run("lightstream-server synth " + std::string(LS_DATA_DIR) +
                       "/hdri/sunset.exr --frames 4 --size 256x256 --out " + d.string());
    EXPECT_EQ(r.status, 0) << r.err;
    return d;
  }();
  return dir;
}

std::string sourceArgs() {
  const fs::path& d = recording();
  return "--source 'files:" + (d / "frame_*.png").string() + "' --lens " +
         (d / "lens.yaml").string() + " --response " + (d / "response.yaml").string();
}

class OnePathWeights : public ::testing::TestWithParam<std::string> {};

// Equal-power layers and cell-weighted levels alike: what listen receives is what sample wrote.
TEST_P(OnePathWeights, ServeSendsTheLightsSampleComputes) {
  const fs::path dir = test::tempDir() / GetParam();
  fs::create_directories(dir);
  const std::string opts =
      " --lights 72 --method standard --pattern halton --filter none --weights " + GetParam();
  const auto sampled = run("lightstream-server sample " + sourceArgs() + opts + " --json " +
                           (dir / "sample.json").string());
  ASSERT_EQ(sampled.status, 0) << sampled.err;

  const int port = test::freeTcpPort();
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(port);
  const pid_t server = ::fork();
  if (server == 0) {
    const std::string cmd = std::string(LS_BIN_DIR) + "/lightstream-server serve " + sourceArgs() +
                            " --loop --fps 30 --bind " + ep + opts + " > " +
                            (dir / "serve.log").string() + " 2>&1";
    ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const auto listened = run("lightstream-server listen --connect " + ep + " --weights " +
                            GetParam() + " --frames 12 --timeout 20 -q --json " + (dir / "listen.json").string());
  ::kill(server, SIGTERM);
  ::waitpid(server, nullptr, 0);
  ASSERT_EQ(listened.status, 0) << listened.err;

  const auto a = nlohmann::json::parse(test::readFile(dir / "sample.json"));
  const auto b = nlohmann::json::parse(test::readFile(dir / "listen.json"));
  ASSERT_EQ(a["frames"].size(), 4u);
  ASSERT_EQ(b["frames"].size(), 12u);
  double worstAngle = 0.0, worstColour = 0.0;
  for (const auto& f : b["frames"]) {
    // Served frame s is input file s mod 4 (the looped recording).
    const auto& want = a["frames"][f["index"].get<std::size_t>() % 4]["lights"];
    const auto& got = f["lights"];
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      double d2 = 0.0, y = 0.0, err = 0.0;
      for (int c = 0; c < 3; ++c) {
        const double d = got[i]["direction"][c].get<double>() - want[i]["direction"][c].get<double>();
        d2 += d * d;
        y = std::max(y, want[i]["rgb"][c].get<double>());
      }
      for (int c = 0; c < 3; ++c)
        err = std::max(err, std::abs(got[i]["rgb"][c].get<double>() -
                                     want[i]["rgb"][c].get<double>()) / y);
      worstAngle = std::max(worstAngle, std::sqrt(d2));  // chord = angle here
      worstColour = std::max(worstColour, err);
    }
  }
  std::printf("served vs sampled: worst direction %.2e rad, worst colour %.2e of the light\n",
              worstAngle, worstColour);
  // The wire's quantisation, nothing more: 16-bit octahedral directions, 8-bit chromaticity.
  EXPECT_LT(worstAngle, 1e-4);
  EXPECT_LT(worstColour, 0.01);
}

INSTANTIATE_TEST_SUITE_P(Weights, OnePathWeights, ::testing::Values("equal", "cells"));

TEST(OnePathCli, BenchReportsTheErrorOfTheLightsSampleWrites) {
  const std::string map = std::string(LS_DATA_DIR) + "/hdri/night.exr";
  for (const std::string method : {"havran", "standard"}) {
    // sample's defaults: pattern sobol, cell weights (the bench's chosen configuration).
    const auto s = run("lightstream-server sample " + map + " --lights 72 --method " + method +
                       " --json /dev/null");
    ASSERT_EQ(s.status, 0) << s.err;
    std::smatch m;
    ASSERT_TRUE(std::regex_search(s.err, m, std::regex(R"(diffuse error ([0-9.e-]+))"))) << s.err;
    const double sampleError = std::stod(m[1]);
    const auto b = run("lightstream-server bench --maps " + map + " --lights 72 --methods " +
                       method + " --repeats 1");
    ASSERT_EQ(b.status, 0) << b.err;
    ASSERT_TRUE(std::regex_search(b.out, m,
                                  std::regex("\\| night \\| [a-z]+ \\| " + method +
                                             R"( \| sobol \| cells \| 72 \| [0-9.]+ \| [0-9.]+ \| ([0-9.]+) \|)")))
        << b.out;
    EXPECT_NEAR(std::stod(m[1]), sampleError, 1e-4) << method;
  }
}

}  // namespace
}  // namespace ls
