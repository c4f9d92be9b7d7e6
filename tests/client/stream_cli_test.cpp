// lightstream-client on a light stream, headless (EGL, llvmpipe): the prefix it takes, tone
// mapping on a steady stream, a server that vanishes and returns (with another light), junk
// and non-finite lights on the wire, an empty stream, bad files with --connect, and one window
// under xvfb-run. Streams come from lightstream-server serve (synth: camera) or, where the test
// must know every light sent, from a publisher of its own (stream_util.h). Every run asserts
// zero GL errors from --stats.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "client/client_util.h"
#include "client/stream_util.h"
#include "ls/wire/topic.h"

namespace ls {
namespace {

namespace fs = std::filesystem;
using test::Background;
using test::FakeStream;
using test::readPicture;
using test::readStats;
using test::tempDir;

constexpr const char* kSmall = " --width 96 --height 72";

std::string synth(const std::string& map) {
  return "'synth:" + std::string(LS_DATA_DIR) + "/hdri/" + map + "'";
}

std::string serveArgs(const std::string& map, const std::string& bind, int lights = 216,
                      double fps = 20.0) {
  // LS_SERVER_BIN_DIR: this build's bin/, or the one -DLS_TEST_SERVER_BIN_DIR names (the
  // sanitizer build of deploy/test.sh runs the release build's server, not one of its own)
  return std::string(LS_SERVER_BIN_DIR) + "/lightstream-server serve --source " + synth(map) +
         " --bind '" + bind + "' --fps " +
         std::to_string(fps) + " --lights " + std::to_string(lights);
}

// The tests that run serve skip, saying why, where there is no lightstream-server to run: a
// client-only build (-DLS_BUILD_SERVER=OFF) without -DLS_TEST_SERVER_BIN_DIR.
#define LS_REQUIRE_SERVER()                                                                  \
  do {                                                                                       \
    const fs::path exe = fs::path(LS_SERVER_BIN_DIR) / "lightstream-server";                 \
    if (!fs::exists(exe))                                                                    \
      GTEST_SKIP() << exe.string() << " does not exist: a client-only build; configure with " \
                   << "-DLS_TEST_SERVER_BIN_DIR=<a build's bin/> to run the serve tests";     \
  } while (0)

constexpr const char* kServing = "serving .* on (tcp://[0-9.]+:[0-9]+)";

std::string frameName(int k, const char* ext) {
  char name[40];
  std::snprintf(name, sizeof name, "frame-%06d.%s", k, ext);
  return name;
}

int count(const std::string& s, const std::regex& r) {
  return static_cast<int>(std::distance(std::sregex_iterator(s.begin(), s.end(), r),
                                        std::sregex_iterator()));
}

void expectCleanStats(const nlohmann::json& s, int frames) {
  EXPECT_EQ(s.value("gl_errors", -1), 0) << s.dump();
  EXPECT_EQ(s.value("frames", 0), frames) << s.dump();
  EXPECT_EQ(s.value("source", ""), "stream") << s.dump();
}

TEST(StreamCli, PrefixOfAStreamEqualsItsRescaledFirstLights) {
  // --lights 72 on a 216-light stream == the first 72 (decoded) lights rescaled by 216 / 72.
  const LightSet all = test::spreadLights(216, 11);
  FakeStream stream([&](std::uint64_t) { return all; });
  ASSERT_FALSE(stream.endpoint().empty());
  const fs::path out = tempDir() / "sprefix";
  const fs::path stats = tempDir() / "sprefix.json";
  const auto r = test::client("--connect " + stream.endpoint() + " --lights 72" + kSmall +
                              " --format exr --tonemap none --frames 3 --timeout 20 --out " +
                              out.string() + " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json s = readStats(stats);
  expectCleanStats(s, 3);
  EXPECT_EQ(s.value("stream_lights", 0), 72) << s.dump();
  // Layers 0..2 hold exactly 8, 24, 72 lights: three layers, no more.
  EXPECT_EQ(s.value("layers_subscribed", 0), 3) << s.dump();
  const Image streamed = readPicture(out / frameName(2, "exr"));

  const LightSet decoded = test::throughTheWire(all);
  ASSERT_EQ(decoded.size(), 216u);
  const fs::path first = test::writeLights("sprefix-72.json", decoded.prefix(72));
  const fs::path refOut = tempDir() / "sprefix-ref";
  const auto ref = test::client("--lights-json " + first.string() + kSmall +
                                " --format exr --tonemap none --frames 1 --out " + refOut.string());
  ASSERT_EQ(ref.status, 0) << ref.err;
  const Image reference = readPicture(refOut / frameName(0, "exr"));
  ASSERT_FALSE(streamed.rgb.empty());
  EXPECT_GT(test::meanValue(reference), 0.0);
  EXPECT_LE(test::maxRelativeDifference(streamed, reference), 1e-5);
  // The whole list renders differently (so the comparison can fail).
  const fs::path whole = test::writeLights("sprefix-216.json", decoded);
  const fs::path wholeOut = tempDir() / "sprefix-216";
  ASSERT_EQ(test::client("--lights-json " + whole.string() + kSmall +
                         " --format exr --tonemap none --frames 1 --out " + wholeOut.string())
                .status,
            0);
  EXPECT_GT(test::maxRelativeDifference(readPicture(wholeOut / frameName(0, "exr")), reference),
            1e-3);
}

TEST(StreamCli, ServeStreamIsSteadyAndItsStatsComplete) {
  LS_REQUIRE_SERVER();
  // A static synthetic camera through serve: the tone-mapped display holds steady frame to
  // frame (< 0.5 %), and --stats has every field, with a latency and a byte rate.
  const fs::path log = tempDir() / "steady-serve.log";
  Background server(serveArgs("park.exr", "tcp://127.0.0.1:*"), log);
  const std::string ep = test::waitForEndpoint(log, kServing).value_or("");
  ASSERT_FALSE(ep.empty()) << test::readFile(log);
  const fs::path out = tempDir() / "steady";
  const fs::path stats = tempDir() / "steady.json";
  const int n = 16;
  const auto r = test::client("--connect " + ep + kSmall + " --shadows 4 --frames " + std::to_string(n) +
                              " --timeout 30 --out " + out.string() + " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json s = readStats(stats);
  expectCleanStats(s, n);
  for (const char* key : {"frames", "seconds", "fps", "frame_ms", "lights", "shadow_maps",
                          "stream_lights", "layers_subscribed", "bytes", "bytes_per_second",
                          "latency_ms", "gl_errors", "rejected", "zmq_malformed", "budget",
                          "frames_not_shown", "skipped_by_renderer", "lost_frames"}) {
    EXPECT_TRUE(s.contains(key)) << key << " " << s.dump();
  }
  EXPECT_GT(s.value("fps", 0.0), 0.0);
  EXPECT_EQ(s.value("stream_lights", 0), 216);
  // The default: the largest cell level (216 lights, level 3 of 8, 24, 72, 216), no layers.
  EXPECT_EQ(s.value("layers_subscribed", -1), 0);
  EXPECT_EQ(s.value("level_subscribed", -1), 3);
  EXPECT_GT(s.value("bytes_per_second", 0.0), 0.0);
  // The default path carries the environment image (serve --backdrop-hz 1, client --backdrop):
  // at least one, within its bound, counted in the bytes.
  ASSERT_TRUE(s["backdrop"].is_object()) << s.dump();
  EXPECT_GE(s["backdrop"].value("images", 0), 1);
  EXPECT_LE(s["backdrop"].value("bytes", 0),
            (s["backdrop"].value("images", 0) + 1) * (16384 + 64));  // + a sticky re-send
  EXPECT_LT(s["backdrop"].value("bytes", 0), s.value("bytes", 0));
  EXPECT_GT(s["frame_ms"].value("median", 0.0), 0.0);
  EXPECT_GE(s["frame_ms"].value("p99", 0.0), s["frame_ms"].value("median", 0.0));
  // The publisher's last-value cache re-sends layers to late joiners: those come back as
  // stale or duplicate (and are dropped); nothing else may be refused on a healthy stream.
  EXPECT_EQ(s["rejected"].value("total", -1),
            s["rejected"].value("stale", 0) + s["rejected"].value("duplicate", 0))
      << s.dump();
  // Capture -> displayed on one host (the synthetic camera stamps the host's monotonic clock
  // under serve, as a camera does): positive and a few frame times at most (llvmpipe on a
  // loaded host takes up to a second per frame).
  ASSERT_TRUE(s["latency_ms"].is_object()) << s.dump();
  EXPECT_EQ(s["latency_ms"].value("samples", 0), n);
  EXPECT_EQ(s["latency_ms"].value("from", ""), "capture") << s.dump();
  // A node slower than the stream misses frames: each one either arrived whole and was
  // replaced in the mailbox, or never arrived whole (one level, no budget change here).
  EXPECT_LE(s.value("frames_not_shown", -1),
            s.value("skipped_by_renderer", 0) + s.value("lost_frames", 0))
      << s.dump();
  EXPECT_GT(s["latency_ms"].value("p50", 0.0), 0.0);
  EXPECT_LT(s["latency_ms"].value("p99", 1e9), 5000.0);
  std::vector<double> mean;
  for (int k = 0; k < n; ++k) mean.push_back(test::meanValue(readPicture(out / frameName(k, "png"))));
  ASSERT_GT(mean[0], 0.05);
  for (int k = 1; k < n; ++k) {
    EXPECT_LT(std::abs(mean[k] - mean[k - 1]) / mean[k - 1], 0.005) << k;
  }
  EXPECT_EQ(server.stop(), 0);
}

TEST(StreamCli, CellWeightsTakeOneCompleteLevel) {
  LS_REQUIRE_SERVER();
  // serve's default publishes layers and cell-weighted levels; --weights cells --lights 72
  // takes exactly level 2 (8, 24, 72, 216), whose 72 lights carry the whole frame's power, so
  // the picture is as bright as the 216-light layers' (within the levels' own error).
  const fs::path log = tempDir() / "cells-serve.log";
  Background server(serveArgs("park.exr", "tcp://127.0.0.1:*"), log);
  const std::string ep = test::waitForEndpoint(log, kServing).value_or("");
  ASSERT_FALSE(ep.empty()) << test::readFile(log);
  const int n = 4;
  double brightness[2] = {0.0, 0.0};
  for (int w = 0; w < 2; ++w) {
    const std::string weights = w == 0 ? "equal" : "cells";
    const fs::path out = tempDir() / ("cells-" + weights);
    const fs::path stats = tempDir() / ("cells-" + weights + ".json");
    const auto r = test::client("--connect " + ep + kSmall + " --shadows 0 --weights " + weights +
                                (w == 0 ? std::string() : std::string(" --lights 72")) +
                                " --frames " + std::to_string(n) + " --format exr --tonemap none"
                                " --timeout 30 --out " + out.string() + " --stats " +
                                stats.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const nlohmann::json s = readStats(stats);
    expectCleanStats(s, n);
    if (w == 1) {
      EXPECT_EQ(s.value("level_subscribed", -1), 2) << s.dump();
      EXPECT_EQ(s.value("layers_subscribed", -1), 0) << s.dump();
      EXPECT_EQ(s["lights"].value("last", 0), 72) << s.dump();
      EXPECT_NE(s.value("budget_choice", "").find("level 2"), std::string::npos) << s.dump();
    } else {
      EXPECT_EQ(s.value("level_subscribed", 0), -1) << s.dump();
    }
    brightness[w] = test::meanValue(readPicture(out / frameName(n - 1, "exr")));
    ASSERT_TRUE(std::isfinite(brightness[w]));
  }
  ASSERT_GT(brightness[0], 0.0);
  EXPECT_NEAR(brightness[1] / brightness[0], 1.0, 0.05) << brightness[0] << " " << brightness[1];
  EXPECT_EQ(server.stop(), 0);
}

TEST(StreamCli, FrameBudgetMovesTheSubscriptionBetweenLevelsWithoutAGap) {
  LS_REQUIRE_SERVER();
  // --frame-ms far below what llvmpipe can do on serve's 216-light cell levels: the level
  // budget steps the subscription down (216 -> ... -> 8 lights) before it gives up shadow maps,
  // each change is in the stats trace with its frame and why, and every change of the
  // subscription is make-before-break: the old level is shown until the new one's first frame,
  // no frame is lost to it and none is shown without lights.
  const fs::path log = tempDir() / "levels-serve.log";
  Background server(serveArgs("park.exr", "tcp://127.0.0.1:*"), log);
  const std::string ep = test::waitForEndpoint(log, kServing).value_or("");
  ASSERT_FALSE(ep.empty()) << test::readFile(log);
  const fs::path stats = tempDir() / "levels.json";
  const int n = 90;
  // Not quiet: the log says every change once
  const auto r = test::run("lightstream-client --headless --connect " + ep + kSmall +
                           " --shadows 8 --frame-ms 0.2 --frames " + std::to_string(n) +
                           " --timeout 30 --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json s = readStats(stats);
  expectCleanStats(s, n);
  const nlohmann::json& lv = s["budget"]["levels"];
  ASSERT_TRUE(lv.value("active", false)) << s.dump();
  EXPECT_EQ(lv["ladder"], nlohmann::json({8, 24, 72, 216})) << s.dump();
  const nlohmann::json& trace = lv["trace"];
  ASSERT_GE(trace.size(), 3u) << s.dump();
  EXPECT_EQ(trace[0].value("level", -1), 3) << s.dump();  // the start: every light
  // Down the lights first (shadow maps kept, clipped to the level's lights), then the maps
  int prevLevel = 3, lowest = 3;
  std::size_t prevShadows = 8;
  bool shadowsGiven = false;
  for (std::size_t i = 1; i < trace.size(); ++i) {
    const int level = trace[i].value("level", -1);
    const std::size_t shadows = trace[i].value("shadows", 0u);
    EXPECT_FALSE(trace[i].value("why", "").empty()) << trace[i].dump();
    if (level < prevLevel) {
      EXPECT_FALSE(shadowsGiven) << trace.dump();
    }
    if (shadows < prevShadows && level == prevLevel) {
      EXPECT_EQ(level, 0) << trace.dump();
      shadowsGiven = true;
    }
    lowest = std::min(lowest, level);
    prevLevel = level;
    prevShadows = shadows;
  }
  EXPECT_EQ(lowest, 0) << trace.dump();
  EXPECT_LT(s.value("level_subscribed", 3), 3) << s.dump();
  // The subscription changes as shown: old level until the new one's first (newer) frame
  const nlohmann::json& switches = lv["switches"];
  ASSERT_GE(switches.size(), 1u) << s.dump();
  for (const nlohmann::json& w : switches) {
    EXPECT_LT(w.value("to", 9), w.value("from", -1)) << w.dump();
    EXPECT_GE(w.value("shown_frame", 0), w.value("asked_frame", 1)) << w.dump();
    EXPECT_GT(w.value("first_new_sequence", 0), w.value("last_old_sequence", 0)) << w.dump();
  }
  // No frame lost to a subscription change, none shown dark
  EXPECT_EQ(s.value("lost_frames", -1), 0) << s.dump();
  EXPECT_GE(s["lights"].value("min", 0), 8) << s.dump();
  EXPECT_EQ(s["rejected"].value("total", -1),
            s["rejected"].value("stale", 0) + s["rejected"].value("duplicate", 0))
      << s.dump();
  // Said once per change in the log
  const std::string said = r.out + r.err;
  EXPECT_EQ(count(said, std::regex("budget: level ")), static_cast<int>(trace.size())) << said;
  EXPECT_EQ(count(said, std::regex("subscription: level ")), static_cast<int>(switches.size()))
      << said;
  EXPECT_EQ(server.stop(), 0);
}

TEST(StreamCli, ServerVanishesAndReturnsWithOtherLight) {
  LS_REQUIRE_SERVER();
  // serve (park) is killed; the client keeps its last lights and says so once; serve returns on
  // the same port with a much darker map (night); the client resumes, says so once, and its
  // tone mapping adapts to the step within the stated time (90 % in tau ln 10 = 1.15 s).
  const int port = test::freeTcpPort();
  ASSERT_GT(port, 0);
  const std::string bind = "tcp://127.0.0.1:" + std::to_string(port);
  const fs::path dir = tempDir();
  auto server = std::make_unique<Background>(serveArgs("park.exr", bind), dir / "vanish-a.log");
  ASSERT_TRUE(test::waitForEndpoint(dir / "vanish-a.log", kServing).has_value());
  const fs::path out = dir / "vanish";
  const fs::path stats = dir / "vanish.json";
  // Frames drawn while the server is away depend on the host's load: 90 leaves >= 30 after.
  const int n = 90;
  Background client("lightstream-client --headless --connect " + bind + kSmall +
                        " --shadows 0 --frames " +
                        std::to_string(n) + " --timeout 30 --out " + out.string() + " --stats " +
                        stats.string(),
                    dir / "vanish-client.log");
  ASSERT_TRUE(client.waitFor(std::regex("taking level [0-9]+"), 20.0)) << client.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  server->stop(SIGKILL);  // vanishes: no goodbye
  ASSERT_TRUE(client.waitFor(std::regex("server silent; keeping the last 216 lights"), 10.0))
      << client.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  server = std::make_unique<Background>(serveArgs("night.exr", bind), dir / "vanish-b.log");
  EXPECT_EQ(client.wait(60.0), 0) << client.log();
  const std::string log = client.log();
  EXPECT_EQ(count(log, std::regex("server silent")), 1) << log;
  EXPECT_EQ(count(log, std::regex("server back")), 1) << log;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m, std::regex("resuming at frame ([0-9]+)"))) << log;
  const int resumed = std::stoi(m[1].str());
  const nlohmann::json s = readStats(stats);
  expectCleanStats(s, n);
  EXPECT_EQ(s.value("server_silences", 0), 1) << s.dump();
  ASSERT_GE(resumed, 5);
  ASSERT_LE(resumed, n - 30) << "too few frames after the return to see the adaptation";
  std::vector<double> mean;
  for (int k = 0; k < n; ++k) mean.push_back(test::meanValue(readPicture(out / frameName(k, "png"))));
  const double before = mean[resumed - 1], jumped = mean[resumed], settled = mean[n - 1];
  // The last frame before the silence is the light kept; the darker map shows at once, then
  // the exposure adapts back up towards the key.
  EXPECT_LT(jumped, before * 0.8) << before << " -> " << jumped;
  EXPECT_GT(settled, jumped * 1.2) << jumped << " -> " << settled;
  // Each displayed frame is at least one stream period (50 ms) of adaptation, so 25 displayed
  // frames are >= 1.25 s > 1.15 s: from there within 10 % of the step from its end.
  for (int k = resumed + 25; k < n; ++k) {
    EXPECT_LE(std::abs(mean[k] - settled), 0.1 * (settled - jumped)) << k;
  }
}

TEST(StreamCli, JunkMessagesAreCountedAndIgnored) {
  // After every frame: garbage on layer 0's topic, on StreamInfo's, and on a topic of the
  // stream that does not exist. The frames still arrive and render; the junk is counted.
  const LightSet all = test::spreadLights(72, 12);
  const std::string junk = "\x08\x96\x01 this is not a LightFrame";
  FakeStream stream([&](std::uint64_t) { return all; },
                    [&](net::Publisher& p, std::uint64_t) {
                      p.publish(wire::topicForLayer("default", 0), junk);
                      p.publish(wire::topicForLayer("default", 1), std::string_view("\xff\xff"));
                      p.publish(wire::topicForInfo("default"), junk);
                      p.publish("ls1/default/layer/77/", junk);
                    });
  ASSERT_FALSE(stream.endpoint().empty());
  const fs::path out = tempDir() / "junk";
  const fs::path stats = tempDir() / "junk.json";
  const auto r = test::client("--connect " + stream.endpoint() + kSmall +
                              " --format exr --tonemap none --frames 10 --timeout 20 --out " +
                              out.string() + " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json s = readStats(stats);
  expectCleanStats(s, 10);
  EXPECT_GE(s["rejected"].value("total", 0), 10) << s.dump();
  EXPECT_GE(s["rejected"].value("malformed", 0), 10) << s.dump();
  EXPECT_EQ(s.value("stream_lights", 0), 72);
  // What was rendered is the stream's lights, untouched by the junk.
  const fs::path ref = test::writeLights("junk-ref.json", test::throughTheWire(all));
  const fs::path refOut = tempDir() / "junk-ref";
  ASSERT_EQ(test::client("--lights-json " + ref.string() + kSmall +
                         " --format exr --tonemap none --frames 1 --out " + refOut.string())
                .status,
            0);
  EXPECT_LE(test::maxRelativeDifference(readPicture(out / frameName(9, "exr")),
                                        readPicture(refOut / frameName(0, "exr"))),
            1e-5);
}

TEST(StreamCli, NonFiniteLightsNeverReachAPixel) {
  // Every other frame is a light list of NaN and infinity. The wire carries no NaN (the encoder
  // writes such values as 0 / +z, the decoder refuses non-finite codes), the client checks
  // again: every pixel of every frame is finite and >= 0.
  const LightSet good = test::spreadLights(24, 13);
  LightSet bad;
  for (std::size_t i = 0; i < 24; ++i) {
    const float nan = std::nanf("");
    bad.push(glm::vec3(nan, 0.0f, 1.0f), i % 2 ? glm::vec3(nan) : glm::vec3(INFINITY, 1.0f, 1.0f));
  }
  FakeStream stream([&](std::uint64_t k) { return k % 2 ? bad : good; });
  ASSERT_FALSE(stream.endpoint().empty());
  const fs::path out = tempDir() / "nan";
  const fs::path stats = tempDir() / "nan.json";
  const auto r = test::client("--connect " + stream.endpoint() + kSmall +
                              " --format exr --tonemap none --frames 8 --timeout 20 --out " +
                              out.string() + " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  expectCleanStats(readStats(stats), 8);
  for (int k = 0; k < 8; ++k) {
    const Image im = readPicture(out / frameName(k, "exr"));
    ASSERT_EQ(im.width, 96) << k;
    ASSERT_TRUE(test::allFinite(im)) << k;
    for (float v : im.rgb) ASSERT_GE(v, 0.0f) << k;
  }
}

TEST(StreamCli, AnEmptyStreamGivesBlackValidImages) {
  FakeStream stream([](std::uint64_t) { return LightSet{}; });
  ASSERT_FALSE(stream.endpoint().empty());
  const fs::path out = tempDir() / "empty";
  const fs::path stats = tempDir() / "empty.json";
  const auto r = test::client("--connect " + stream.endpoint() + kSmall +
                              " --format exr --tonemap none --frames 3 --timeout 20 --out " +
                              out.string() + " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json s = readStats(stats);
  expectCleanStats(s, 3);
  EXPECT_EQ(s.value("stream_lights", -1), 0);
  const Image im = readPicture(out / frameName(2, "exr"));
  ASSERT_EQ(im.width, 96);
  for (float v : im.rgb) ASSERT_EQ(v, 0.0f);
}

// --level K takes exactly level K; a K the stream lacks is refused, naming what it has, never
// quietly another level: past the last level of serve's cell levels, or any level of a stream
// of equal layers only.
TEST(StreamCli, ALevelTheStreamLacksIsRefused) {
  FakeStream layersOnly([](std::uint64_t) { return test::spreadLights(24, 3); });
  ASSERT_FALSE(layersOnly.endpoint().empty());
  const auto none = test::client("--connect " + layersOnly.endpoint() + kSmall +
                                 " --level 0 --frames 2 --timeout 20");
  EXPECT_EQ(none.status, 1) << none.err;
  EXPECT_TRUE(test::oneLine(none.err)) << none.err;
  EXPECT_NE(none.err.find("level 0 asked for, but the stream has no light levels"),
            std::string::npos)
      << none.err;

  LS_REQUIRE_SERVER();
  const fs::path log = tempDir() / "level-serve.log";
  Background server(serveArgs("park.exr", "tcp://127.0.0.1:*"), log);
  const std::optional<std::string> ep = test::waitForEndpoint(log, kServing);
  ASSERT_TRUE(ep) << test::readFile(log);
  // 216 lights: levels 8, 24, 72, 216 (0..3)
  const auto nine = test::client("--connect " + *ep + kSmall + " --level 9 --frames 2 --timeout 20");
  EXPECT_EQ(nine.status, 1) << nine.err;
  EXPECT_TRUE(test::oneLine(nine.err)) << nine.err;
  EXPECT_NE(nine.err.find("level 9 asked for, but the stream has levels 0..3"), std::string::npos)
      << nine.err;
  const fs::path stats = tempDir() / "level-two.json";
  const auto two = test::client("--connect " + *ep + kSmall + " --level 2 --frames 3 --timeout 20" +
                                " --stats " + stats.string());
  ASSERT_EQ(two.status, 0) << two.err;
  const nlohmann::json s = readStats(stats);
  EXPECT_EQ(s.value("level_subscribed", -2), 2) << s.dump();
  EXPECT_EQ(s["lights"].value("last", 0), 72) << s.dump();
  EXPECT_EQ(server.stop(), 0);
}

TEST(StreamCli, BadFilesAndNoServerAreOneLine) {
  const fs::path broken = tempDir() / "broken-stream.ply";
  { std::ofstream(broken) << "ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n"; }
  const std::string nobody = "tcp://127.0.0.1:" + std::to_string(test::freeTcpPort());
  for (const std::string& args :
       {"--connect " + nobody + " --scene /no/such/scene.glb",
        "--connect " + nobody + " --scene " + broken.string(),
        "--connect " + nobody + " --timeout 1"}) {
    SCOPED_TRACE(args);
    const auto r = test::client(args + " --frames 1");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_TRUE(test::oneLine(r.err)) << r.err;
  }
  // Without a display and without --headless: one line naming --headless.
  const std::string cmd = "env -u DISPLAY -u WAYLAND_DISPLAY " + std::string(LS_BIN_DIR) +
                          "/lightstream-client --connect " + nobody + " --frames 1 -q 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) text += buf;
  EXPECT_EQ(WEXITSTATUS(::pclose(p)), 1) << text;
  EXPECT_TRUE(test::oneLine(text)) << text;
  EXPECT_NE(text.find("--headless"), std::string::npos) << text;
}

TEST(StreamCli, OneWindowUnderXvfb) {
  if (std::system("command -v xvfb-run > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "xvfb-run is not installed: the window test needs an X server";
  }
  const LightSet all = test::spreadLights(72, 14);
  FakeStream stream([&](std::uint64_t) { return all; });
  ASSERT_FALSE(stream.endpoint().empty());
  const fs::path stats = tempDir() / "window.json";
  const std::string cmd = "xvfb-run -a -s '-screen 0 320x240x24' " + std::string(LS_BIN_DIR) +
                          "/lightstream-client -q --connect " + stream.endpoint() +
                          " --width 160 --height 120 --frames 20 --timeout 20 --stats " +
                          stats.string() + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) text += buf;
  ASSERT_EQ(WEXITSTATUS(::pclose(p)), 0) << text;
  const nlohmann::json s = readStats(stats);
  expectCleanStats(s, 20);
  EXPECT_EQ(s.value("stream_lights", 0), 72) << s.dump();
}

}  // namespace
}  // namespace ls
