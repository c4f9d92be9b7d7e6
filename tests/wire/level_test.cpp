// Light levels on the wire (schema 1.2): every level of a `serve --weights cells` frame is one
// complete, self-contained LightFrame on its own topic. The decoded levels are the
// FrameProcessor's cell lists within the quantisation bound stated below; a receiver picks one
// level by light budget, level index, byte rate or target error and says why; the SH ambient
// rides in layer 0 and every level; 1.1 messages still decode; malformed level messages are
// rejected and counted.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "lightstream/v1/lightstream.pb.h"
#include "ls/core/frame_processor.h"
#include "ls/core/mapping.h"
#include "ls/core/reference.h"
#include "ls/wire/assembler.h"
#include "ls/wire/frame_receiver.h"
#include "ls/wire/quantize.h"
#include "ls/wire/stream_writer.h"
#include "wire/test_lights.h"

#include "wire/cell_levels.h"

namespace ls::wire {
namespace {

namespace pb = lightstream::v1;

// The quantisation bound of one decoded level light against the FrameProcessor's light:
// - direction: the 16+16-bit octahedral code's worst angle, < 5e-5 rad (quantize_test.cpp);
// - luminance: half a log-luminance step (2^(1/2048) - 1 = 3.4e-4) times the per-channel
//   scale that makes the decoded list sum to the level's total; bound 1e-3 relative;
// - each rgb channel: 8+8-bit chromaticity over the frame's range: 2.5 % of the light's r + g + b
//   over the full range (quantize_test.cpp); these maps' per-frame ranges are narrower, bound
//   0.5 % (measured 9e-4);
// - the level's total rgb: the float total the message carries, 1e-6 relative.
constexpr double kDirectionBoundRad = 5e-5;
constexpr double kLuminanceBound = 1e-3;
constexpr double kChannelBound = 0.005;  // measured <= 9.1e-4 here; full-range worst 0.025
constexpr double kTotalBound = 1e-6;

struct FakeClock {
  std::uint64_t t = 1'000'000'000;
  std::function<std::uint64_t()> fn() {
    return [this] { return t; };
  }
};

constexpr std::size_t kN = 648;  // levels 8, 24, 72, 216, 648

FrameProcessorOptions cellOptions(std::size_t n = kN) { return ls::test::cellLevelOptions(n); }

StreamWriterOptions writerOptions(FakeClock& clock, bool layers, bool levels) {
  StreamWriterOptions o;
  o.info.streamId = "cam";
  o.info.fps = 20.0f;
  o.info.method = "havran";
  o.info.filter = "none";
  o.layers = layers;
  o.levels = levels;
  o.levelWeighting = "cells";
  o.clock = clock.fn();
  return o;
}

void feedAll(FrameReceiver& r, const MemorySink& sink, std::size_t from = 0) {
  for (std::size_t i = from; i < sink.messages.size(); ++i)
    r.feed(sink.messages[i].topic, bytesOf(sink.messages[i].payload), sink.messages[i].logTimeNs);
}

FrameReceiverOptions cellsReceiver() {
  FrameReceiverOptions o;
  o.stream = "cam";
  o.budget.weights = StreamWeights::Cells;
  return o;
}

double angle(const glm::vec3& a, const glm::vec3& b) {
  const glm::dvec3 x = glm::normalize(glm::dvec3(a)), y = glm::normalize(glm::dvec3(b));
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y));
}

struct NamedMap {
  const char* name;
  PolarMap map;
};

std::vector<NamedMap> maps() {
  return {{"gradient", testmaps::skyGradient()},
          {"sun-high", testmaps::sunSky(1.0, 0.4, 0.05, 5000.0)},
          {"sun-low", testmaps::sunSky(4.0, 1.3, 0.03, 20000.0)},
          {"random", testmaps::randomMap(3, -3.0, 3.0)}};
}

TEST(WireLevels, DecodeToTheProcessorsCellListsWithinTheQuantisationBound) {
  for (const NamedMap& m : maps()) {
    FrameProcessor proc(cellOptions());
    const FrameLights& frame = proc.process(m.map, 77);
    ASSERT_EQ(frame.levels.size(), layerBoundaries(kN).size());
    MemorySink sink;
    FakeClock clock;
    StreamWriter w(sink, writerOptions(clock, false, true));
    ASSERT_TRUE(w.writeFrame(frame).ok());
    double worstAngle = 0.0, worstLum = 0.0, worstChannel = 0.0;
    for (std::size_t k = 0; k < frame.levels.size(); ++k) {
      FrameReceiverOptions o = cellsReceiver();
      o.budget.level = static_cast<int>(k);
      FrameReceiver r(o);
      feedAll(r, sink);
      ASSERT_EQ(r.level(), static_cast<int>(k)) << r.choiceReason();
      std::optional<ReceivedFrame> got = r.take();
      ASSERT_TRUE(got) << m.name << " level " << k << ": " << r.stats().describeRejections();
      const LightSet& want = frame.levels[k].lights;
      ASSERT_EQ(got->lights.size(), want.size());
      EXPECT_EQ(got->level, static_cast<int>(k));
      EXPECT_EQ(got->lightCount, want.size());
      EXPECT_EQ(got->meta.captureTimeNs, 77u);
      for (std::size_t i = 0; i < want.size(); ++i) {
        worstAngle = std::max(worstAngle, angle(got->lights.direction[i], want.direction[i]));
        const glm::dvec3 a(got->lights.rgb[i]), b(want.rgb[i]);
        const double ya = luminance(a.x, a.y, a.z), yb = luminance(b.x, b.y, b.z);
        if (yb > 0.0) worstLum = std::max(worstLum, std::abs(ya - yb) / yb);
        const double s = b.x + b.y + b.z;
        if (s > 0.0)
          for (int c = 0; c < 3; ++c) worstChannel = std::max(worstChannel, std::abs(a[c] - b[c]) / s);
      }
      const glm::dvec3 tg = got->lights.totalRgb(), tw = want.totalRgb();
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(tg[c], tw[c], kTotalBound * tw[c] + 1e-30) << m.name;
      // The level is not the rescaled prefix of a larger one: cells of n lights differ from n's
      // share of the larger lists (the test would pass trivially if levels were prefixes)
      if (k + 1 < frame.levels.size()) {
        const LightSet& next = frame.levels[k + 1].lights;
        double diff = 0.0;
        for (std::size_t i = 0; i < want.size(); ++i)
          diff += std::abs(static_cast<double>(want.rgb[i].y) -
                           static_cast<double>(next.rgb[i].y) * static_cast<double>(next.size()) /
                               static_cast<double>(want.size()));
        EXPECT_GT(diff, 1e-3 * tw.y) << m.name << " level " << k;
      }
    }
    std::printf("%-9s levels vs FrameProcessor: direction %.3g rad, luminance %.3g, channel %.3g\n",
                m.name, worstAngle, worstLum, worstChannel);
    EXPECT_LT(worstAngle, kDirectionBoundRad) << m.name;
    EXPECT_LT(worstLum, kLuminanceBound) << m.name;
    EXPECT_LT(worstChannel, kChannelBound) << m.name;
  }
}


// --level K names the level plainly (ReceiverBudget::level): a K the stream has is taken
// exactly; a K it lacks (past its last level, or a stream without levels) is refused and said,
// never quietly replaced by its top level.
TEST(WireLevels, ALevelTheStreamLacksIsRefusedNotReplaced) {
  FrameProcessor proc(cellOptions());
  const FrameLights& frame = proc.process(testmaps::skyGradient(), 5);
  const int count = static_cast<int>(frame.levels.size());
  ASSERT_EQ(count, 5);
  MemorySink levels, layers;
  FakeClock clock;
  StreamWriter wl(levels, writerOptions(clock, false, true));
  ASSERT_TRUE(wl.writeFrame(frame).ok());
  StreamWriter we(layers, writerOptions(clock, true, false));
  ASSERT_TRUE(we.writeFrame(frame).ok());
  const auto levelTopics = [](const FrameReceiver& r) {
    return std::count_if(r.topics().begin(), r.topics().end(), [](const std::string& t) {
      return t.find("/level/") != std::string::npos || t.find("/layer/") != std::string::npos;
    });
  };

  for (const int k : {count, count + 4, 9}) {
    FrameReceiverOptions o = cellsReceiver();
    o.budget.level = k;
    FrameReceiver r(o);
    feedAll(r, levels);
    EXPECT_EQ(r.level(), -1) << k;
    EXPECT_FALSE(r.take()) << k;
    EXPECT_EQ(levelTopics(r), 0) << k;
    EXPECT_EQ(r.refusal(), "level " + std::to_string(k) + " asked for, but the stream has " +
                               "levels 0.." + std::to_string(count - 1));
    EXPECT_NE(r.choiceReason().find(r.refusal()), std::string::npos) << r.choiceReason();
  }
  {
    FrameReceiverOptions o = cellsReceiver();
    o.budget.level = 1;
    FrameReceiver r(o);
    feedAll(r, layers);
    EXPECT_EQ(r.layers(), 0);
    EXPECT_FALSE(r.take());
    EXPECT_NE(r.refusal().find("no light levels"), std::string::npos) << r.refusal();
  }
  for (const int k : {0, count - 1}) {
    FrameReceiverOptions o = cellsReceiver();
    o.budget.level = k;
    FrameReceiver r(o);
    feedAll(r, levels);
    EXPECT_TRUE(r.refusal().empty()) << r.refusal();
    EXPECT_EQ(r.level(), k);
    const std::optional<ReceivedFrame> got = r.take();
    ASSERT_TRUE(got) << k;
    EXPECT_EQ(got->lights.size(), frame.levels[static_cast<std::size_t>(k)].lights.size());
  }
}
TEST(WireLevels, EachLevelIsOneSelfContainedMessageOnItsOwnTopic) {
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  FrameProcessor proc(cellOptions());
  const FrameLights& frame = proc.process(map, 5);
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, writerOptions(clock, false, true));
  ASSERT_TRUE(w.writeFrame(frame).ok());
  // StreamInfo, one message per level, heartbeat; no layer
  const std::vector<std::size_t> ends = layerBoundaries(kN);
  ASSERT_EQ(sink.messages.size(), 2 + ends.size());
  EXPECT_EQ(sink.messages.front().topic, topicForInfo("cam"));
  EXPECT_EQ(sink.messages.back().topic, topicForHeartbeat("cam"));
  Result<StreamInfoData> info = decodeStreamInfo(bytesOf(sink.messages[0].payload));
  ASSERT_TRUE(info.ok()) << info.error();
  EXPECT_TRUE(info->layerBoundaries.empty());
  EXPECT_EQ(info->levels, ends);
  EXPECT_EQ(info->levelWeighting, "cells");
  ASSERT_EQ(info->levelError.size(), ends.size());  // known with the first frame
  EXPECT_EQ(info->levelError.back(), 0.0f);
  for (std::size_t k = 0; k + 1 < ends.size(); ++k) EXPECT_GT(info->levelError[k], 0.0f);
  for (std::size_t k = 0; k < ends.size(); ++k) {
    const MemorySink::Message& msg = sink.messages[1 + k];
    EXPECT_EQ(msg.topic, topicForLevel("cam", static_cast<int>(k)));
    Result<DecodedLayer> l = decodeLayer(msg.payload);
    ASSERT_TRUE(l.ok()) << l.error();
    EXPECT_TRUE(l->isLevel);
    EXPECT_EQ(l->layer, static_cast<int>(k));
    EXPECT_EQ(l->lightCount, ends[k]);
    EXPECT_EQ(l->lights.size(), ends[k]);
    EXPECT_EQ(l->streamLightCount, kN);
    EXPECT_EQ(l->firstLight, 0u);
    // Self-contained: its own fps, filter, error and SH, whichever level it is
    EXPECT_EQ(l->meta.fps, 20.0f);
    EXPECT_EQ(l->meta.filter, "none");
    ASSERT_EQ(l->layerError.size(), 1u);
    EXPECT_EQ(l->layerError[0], info->levelError[k]);
    ASSERT_TRUE(l->meta.sh.has_value());
    // Its lights alone carry the level's power (the sum of the processor's level)
    const glm::dvec3 tw = frame.levels[k].lights.totalRgb();
    EXPECT_NEAR(l->totalRgb.y, tw.y, 1e-6 * tw.y);
  }
  // A receiver fed one level's topic alone (and StreamInfo) gets the whole level
  FrameReceiverOptions o = cellsReceiver();
  o.budget.lights = 72;
  FrameReceiver r(o);
  r.feed(sink.messages[0].topic, bytesOf(sink.messages[0].payload), 0);
  EXPECT_EQ(r.level(), 2);
  const std::vector<std::string> want = {topicForInfo("cam"), topicForHeartbeat("cam"),
                                         topicForStats("cam"), topicForLevel("cam", 2)};
  EXPECT_EQ(r.topics(), want);
  r.feed(sink.messages[3].topic, bytesOf(sink.messages[3].payload), 0);
  std::optional<ReceivedFrame> f = r.take();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->lights.size(), 72u);
  EXPECT_EQ(f->layers, 0);
  EXPECT_EQ(r.stats().rejectedTotal(), 0u);
}

TEST(WireLevels, BothLayersAndLevelsAndEachReceiverTakesItsKind) {
  const PolarMap map = testmaps::sunSky(4.0, 1.3, 0.03, 20000.0);
  FrameProcessor proc(cellOptions(216));
  const FrameLights& frame = proc.process(map, 5);
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, writerOptions(clock, true, true));
  ASSERT_TRUE(w.writeFrame(frame).ok());
  FrameReceiverOptions eq;
  eq.stream = "cam";
  eq.budget.lights = 72;
  eq.budget.weights = StreamWeights::Equal;
  FrameReceiverOptions cells = cellsReceiver();
  cells.budget.lights = 72;
  // The default receiver takes the level (cells) when the stream has levels.
  FrameReceiverOptions byDefault;
  byDefault.stream = "cam";
  byDefault.budget.lights = 72;
  FrameReceiver defaults(byDefault);
  feedAll(defaults, sink);
  EXPECT_EQ(defaults.level(), 2);
  EXPECT_EQ(defaults.layers(), 0);
  FrameReceiver layers(eq), level(cells);
  feedAll(layers, sink);
  feedAll(level, sink);
  EXPECT_EQ(layers.layers(), 3);
  EXPECT_EQ(layers.level(), -1);
  EXPECT_EQ(level.level(), 2);
  EXPECT_EQ(level.layers(), 0);
  std::optional<ReceivedFrame> a = layers.take(), b = level.take();
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->lights.size(), 72u);
  ASSERT_EQ(b->lights.size(), 72u);
  // The same luminous power (both weightings conserve the map's Phi_Y), different lists
  const auto lum = [](const glm::dvec3& c) { return luminance(c.x, c.y, c.z); };
  EXPECT_NEAR(lum(a->lights.totalRgb()), lum(b->lights.totalRgb()), 2e-3 * lum(b->lights.totalRgb()));
  double moved = 0.0;
  for (std::size_t i = 0; i < 72; ++i)
    moved += std::abs(static_cast<double>(a->lights.rgb[i].y - b->lights.rgb[i].y));
  EXPECT_GT(moved, 1e-3 * b->lights.totalRgb().y);
  ASSERT_TRUE(a->sh() && b->sh());
  for (int i = 0; i < 9; ++i) EXPECT_EQ((*a->sh())[i], (*b->sh())[i]);
  EXPECT_EQ(layers.stats().rejectedTotal(), 0u);
  EXPECT_EQ(level.stats().rejectedTotal(), 0u);
  // A cells receiver on a stream without levels takes layers and says so
  MemorySink plain;
  StreamWriter pw(plain, writerOptions(clock, true, false));
  ASSERT_TRUE(pw.writeFrame(frame).ok());
  FrameReceiver fallback(cells);
  feedAll(fallback, plain);
  EXPECT_EQ(fallback.level(), -1);
  EXPECT_EQ(fallback.layers(), 3);
  EXPECT_NE(fallback.choiceReason().find("the stream has no levels"), std::string::npos)
      << fallback.choiceReason();
  ASSERT_TRUE(fallback.take());
}

TEST(WireLevels, ShAmbientRoundTripsWithinTheHalfFloatBound) {
  FrameProcessor proc(cellOptions(72));
  for (const NamedMap& m : maps()) {
    const FrameLights& frame = proc.process(m.map, 1);
    MemorySink sink;
    FakeClock clock;
    StreamWriter w(sink, writerOptions(clock, true, true));
    ASSERT_TRUE(w.writeFrame(frame).ok());
    double biggest = 0.0;
    for (const glm::dvec3& c : frame.sh)
      for (int k = 0; k < 3; ++k) biggest = std::max(biggest, std::abs(c[k]));
    ASSERT_GT(biggest, 0.0);
    int carriers = 0;
    for (const MemorySink::Message& msg : sink.messages) {
      const TopicParts parts = parseTopic(msg.topic);
      if (parts.kind != TopicKind::kLayer && parts.kind != TopicKind::kLevel) continue;
      Result<DecodedLayer> l = decodeLayer(msg.payload);
      ASSERT_TRUE(l.ok()) << l.error();
      // Layer 0 and every level carry it; later layers do not
      const bool carries = parts.kind == TopicKind::kLevel || parts.layer == 0;
      ASSERT_EQ(l->meta.sh.has_value(), carries) << msg.topic;
      if (!carries) continue;
      ++carriers;
      for (int i = 0; i < 9; ++i)
        for (int k = 0; k < 3; ++k) {
          const double want = frame.sh[static_cast<std::size_t>(i)][k];
          const double got = (*l->meta.sh)[static_cast<std::size_t>(i)][k];
          // quantize.h: 2^-11 relative, or 2^-38 of the largest below 2^-27 of it
          EXPECT_LE(std::abs(got - want),
                    std::max(std::ldexp(std::abs(want), -11), std::ldexp(biggest, -38)))
              << m.name << " coefficient " << i << " channel " << k;
        }
    }
    EXPECT_EQ(carriers, 1 + static_cast<int>(layerBoundaries(72).size()));
  }
  // Edge cases: all zero, non-finite (encoded as 0), huge
  ShCoefficients zero{};
  EXPECT_EQ(shDecode(shEncode(zero)).value(), zero);
  ShCoefficients odd{};
  odd[0] = glm::dvec3(std::nan(""), INFINITY, 1e30);
  const std::optional<ShCoefficients> back = shDecode(shEncode(odd));
  ASSERT_TRUE(back);
  EXPECT_EQ((*back)[0].x, 0.0);
  EXPECT_EQ((*back)[0].y, 0.0);
  EXPECT_NEAR((*back)[0].z, 1e30, 1e30 * std::ldexp(1.0, -11));
}

TEST(WireLevels, ReceiverChoosesALevelByBudgetAndSaysWhy) {
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  FrameProcessor proc(cellOptions());
  const FrameLights& frame = proc.process(map, 5);
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, writerOptions(clock, false, true));
  ASSERT_TRUE(w.writeFrame(frame).ok());
  Result<StreamInfoData> info = decodeStreamInfo(bytesOf(sink.messages[0].payload));
  ASSERT_TRUE(info.ok());
  const std::vector<float>& e = info->levelError;
  // Light budget: the largest level within it; below the smallest, the smallest
  for (const auto& [lights, level] : {std::pair<std::size_t, int>{7, 0}, {8, 0}, {71, 1},
                                      {72, 2}, {647, 3}, {100000, 4}}) {
    FrameReceiverOptions o = cellsReceiver();
    o.budget.lights = lights;
    FrameReceiver r(o);
    feedAll(r, sink);
    EXPECT_EQ(r.level(), level) << lights << ": " << r.choiceReason();
    std::optional<ReceivedFrame> f = r.take();
    ASSERT_TRUE(f);
    EXPECT_EQ(f->lights.size(), layerBoundaries(kN)[static_cast<std::size_t>(level)]);
  }
  // Byte rate: the largest level whose estimate fits
  for (int level = 0; level < 5; ++level) {
    FrameReceiverOptions o = cellsReceiver();
    o.budget.bytesPerSecond = FrameReceiver::estimateLevelBytesPerSecond(info.value(), level) * 1.01;
    FrameReceiver r(o);
    feedAll(r, sink);
    EXPECT_EQ(r.level(), level) << r.choiceReason();
    EXPECT_NE(r.choiceReason().find("bytes/s within"), std::string::npos) << r.choiceReason();
  }
  // The estimate is the measured size within 10 %
  for (int level = 0; level < 5; ++level) {
    const MemorySink::Message& msg = sink.messages[1 + static_cast<std::size_t>(level)];
    const double bytes = static_cast<double>(msg.topic.size() + msg.payload.size()) * 20.0;
    EXPECT_NEAR(FrameReceiver::estimateLevelBytesPerSecond(info.value(), level), bytes, 0.1 * bytes)
        << "level " << level;
  }
  // Target error: the smallest level whose estimated error reaches it, and the reason says so
  for (int level = 0; level < 5; ++level) {
    FrameReceiverOptions o = cellsReceiver();
    o.budget.targetError = static_cast<double>(e[static_cast<std::size_t>(level)]) * 1.0001 + 1e-9;
    FrameReceiver r(o);
    feedAll(r, sink);
    EXPECT_EQ(r.level(), level) << r.choiceReason();
    EXPECT_NE(r.choiceReason().find("the smallest level that reaches it"), std::string::npos)
        << r.choiceReason();
    ASSERT_TRUE(r.take());
  }
  // The errors decrease with the level (a larger level is more accurate on this map)
  for (std::size_t k = 0; k + 1 < e.size(); ++k) EXPECT_GT(e[k], e[k + 1]) << k;

  // Newer estimates in StreamInfo's repeats: up at once, down only with a margin
  {
    FrameReceiverOptions o = cellsReceiver();
    o.budget.targetError = 0.01;
    FrameReceiver r(o);
    StreamInfoData repeat = info.value();
    const auto send = [&](std::vector<float> errors) {
      repeat.levelError = std::move(errors);
      const std::string bytes = encodeStreamInfo(repeat);
      r.feed(topicForInfo("cam"), bytesOf(bytes), 0);
    };
    send({0.05f, 0.02f, 0.009f, 0.001f, 0.0f});
    EXPECT_EQ(r.level(), 2) << r.choiceReason();
    send({0.05f, 0.02f, 0.011f, 0.001f, 0.0f});  // level 2 misses the target: up
    EXPECT_EQ(r.level(), 3) << r.choiceReason();
    send({0.05f, 0.02f, 0.0095f, 0.001f, 0.0f});  // level 2 reaches it, without the margin
    EXPECT_EQ(r.level(), 3) << r.choiceReason();
    send({0.05f, 0.02f, 0.0075f, 0.001f, 0.0f});  // within 0.8 of the target: down
    EXPECT_EQ(r.level(), 2) << r.choiceReason();
    send({0.05f, 0.0079f, 0.0075f, 0.001f, 0.0f});
    EXPECT_EQ(r.level(), 1) << r.choiceReason();
    EXPECT_EQ(r.stats().segments, 1u);  // repeats with new estimates are no new segment
  }

  // Layers by target error: the fewest layers whose prefix error (layer 0's layer_error)
  // reaches it, chosen on the first frame's errors
  MemorySink layers;
  StreamWriter lw(layers, writerOptions(clock, true, false));
  ASSERT_TRUE(lw.writeFrame(frame.lights, 5).ok());
  const std::vector<float> le = layerErrors(frame.lights);
  for (int pick = 1; pick <= 5; ++pick) {
    FrameReceiverOptions o;
    o.stream = "cam";
    o.budget.targetError = static_cast<double>(le[static_cast<std::size_t>(pick - 1)]) * 1.0001 + 1e-9;
    // Prefix errors need not fall monotonically: the fewest layers whose error reaches it
    int want = 1;
    while (le[static_cast<std::size_t>(want - 1)] > o.budget.targetError) ++want;
    ASSERT_LE(want, pick);
    FrameReceiver r(o);
    feedAll(r, layers);
    EXPECT_EQ(r.layers(), want) << r.choiceReason();
    EXPECT_NE(r.choiceReason().find("the fewest layers that reach it"), std::string::npos)
        << r.choiceReason();
    // The frame handed out has exactly those layers' lights
    std::optional<ReceivedFrame> f = r.take();
    ASSERT_TRUE(f) << want;
    EXPECT_EQ(f->lights.size(), layerBoundaries(kN)[static_cast<std::size_t>(want - 1)]);
  }
}

TEST(WireLevels, RequestLevelSwitchesOnTheNewLevelsFirstFrameWithoutAGap) {
  // Make-before-break: while the new level's topic is only being subscribed, frames of the old
  // level keep coming out; the first newer frame of the new level takes over; no sequence is
  // skipped; the old topic leaves topics() only then.
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  FrameProcessor proc(cellOptions());
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, writerOptions(clock, false, true));
  std::vector<std::size_t> starts;  // first message of each frame in the sink
  for (int f = 0; f < 5; ++f) {
    clock.t += 50'000'000;
    starts.push_back(sink.messages.size());
    ASSERT_TRUE(w.writeFrame(proc.process(map, 100 + static_cast<std::uint64_t>(f))).ok());
  }
  starts.push_back(sink.messages.size());
  FrameReceiverOptions o = cellsReceiver();
  o.budget.adaptLevel = false;
  FrameReceiver r(o);
  // Feeds frame f's messages on the topics the receiver subscribes to now (a subscriber's view).
  const auto feedFrame = [&](int f, const std::vector<std::string>& topics) {
    for (std::size_t i = starts[static_cast<std::size_t>(f)]; i < starts[static_cast<std::size_t>(f) + 1]; ++i) {
      const MemorySink::Message& m = sink.messages[i];
      if (std::find(topics.begin(), topics.end(), m.topic) == topics.end()) continue;
      r.feed(m.topic, bytesOf(m.payload), m.logTimeNs);
    }
  };
  feedFrame(0, {topicForInfo("cam"), topicForLevel("cam", 4)});
  ASSERT_EQ(r.level(), 4) << r.choiceReason();
  std::optional<ReceivedFrame> got = r.take();
  ASSERT_TRUE(got);
  EXPECT_EQ(got->level, 4);
  EXPECT_FALSE(r.requestLevel(5, "no such level"));
  ASSERT_TRUE(r.requestLevel(2, "test: smaller"));
  EXPECT_EQ(r.pendingLevel(), 2);
  EXPECT_EQ(r.level(), 4);
  const std::vector<std::string> both = r.topics();
  EXPECT_NE(std::find(both.begin(), both.end(), topicForLevel("cam", 2)), both.end());
  EXPECT_NE(std::find(both.begin(), both.end(), topicForLevel("cam", 4)), both.end());
  // Frame 1: the subscription to level 2 has not reached the publisher yet: level 4 as before
  feedFrame(1, {topicForLevel("cam", 4)});
  got = r.take();
  ASSERT_TRUE(got);
  EXPECT_EQ(got->level, 4);
  EXPECT_EQ(got->meta.sequence, 1u);
  // Frame 1 again at level 2 (the publisher's last value, sent on subscription): not newer
  feedFrame(1, {topicForLevel("cam", 2)});
  EXPECT_FALSE(r.take());
  EXPECT_EQ(r.level(), 4);
  // Frame 2 on both: level 2 takes over (its lights, its reason), level 4's copy is ignored
  feedFrame(2, r.topics());
  EXPECT_EQ(r.level(), 2);
  EXPECT_EQ(r.pendingLevel(), -1);
  got = r.take();
  ASSERT_TRUE(got);
  EXPECT_EQ(got->level, 2);
  EXPECT_EQ(got->meta.sequence, 2u);
  EXPECT_EQ(got->lights.size(), layerBoundaries(kN)[2]);
  EXPECT_NE(r.choiceReason().find("test: smaller"), std::string::npos) << r.choiceReason();
  const std::vector<std::string> after = r.topics();
  EXPECT_EQ(std::find(after.begin(), after.end(), topicForLevel("cam", 4)), after.end());
  // Level 4 messages still in flight change nothing
  feedFrame(3, {topicForLevel("cam", 4), topicForLevel("cam", 2)});
  got = r.take();
  ASSERT_TRUE(got);
  EXPECT_EQ(got->level, 2);
  // Asking for the level taken cancels a pending switch
  ASSERT_TRUE(r.requestLevel(3, "up"));
  ASSERT_TRUE(r.requestLevel(2, "cancel"));
  EXPECT_EQ(r.pendingLevel(), -1);
  feedFrame(4, {topicForLevel("cam", 3), topicForLevel("cam", 2)});
  got = r.take();
  ASSERT_TRUE(got);
  EXPECT_EQ(got->level, 2);
  EXPECT_EQ(r.stats().missedFrames, 0u);
  EXPECT_EQ(r.stats().lostFrames, 0u);
  EXPECT_EQ(r.stats().rejectedTotal(), 0u) << r.stats().describeRejections();
}

TEST(WireLevels, WithoutAdaptLevelARateBudgetKeepsTheFirstChoice) {
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  FrameProcessor proc(cellOptions());
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, writerOptions(clock, false, true));
  ASSERT_TRUE(w.writeFrame(proc.process(map, 1)).ok());
  Result<StreamInfoData> info = decodeStreamInfo(bytesOf(sink.messages[0].payload));
  ASSERT_TRUE(info.ok());
  for (const bool adapt : {true, false}) {
    FrameReceiverOptions o = cellsReceiver();
    o.budget.bytesPerSecond = FrameReceiver::estimateLevelBytesPerSecond(info.value(), 4) * 1.01;
    o.budget.adaptLevel = adapt;
    FrameReceiver r(o);
    feedAll(r, sink);
    ASSERT_EQ(r.level(), 4);
    // Ten times the budget arrives (on other topics) for seconds: the adapting receiver steps
    // down, the other leaves the level to its owner.
    std::vector<std::uint8_t> junk(static_cast<std::size_t>(o.budget.bytesPerSecond), 0);
    std::uint64_t t = sink.messages.back().logTimeNs;
    for (int i = 0; i < 40; ++i) {
      t += 100'000'000;
      r.feed(topicForHeartbeat("cam"), junk, t);
      r.tick(t);
    }
    EXPECT_EQ(r.level() < 4, adapt) << r.choiceReason();
  }
}

TEST(WireLevels, LevelErrorsAreTheIrradianceErrorsAgainstTheLargestLevel) {
  const PolarMap map = testmaps::sunSky(4.0, 1.3, 0.03, 20000.0);
  FrameProcessor proc(cellOptions(216));
  const FrameLights& frame = proc.process(map, 5);
  std::vector<const LightSet*> lists;
  for (const LightLevel& l : frame.levels) lists.push_back(&l.lights);
  const std::vector<float> e = levelErrors(lists);
  ASSERT_EQ(e.size(), lists.size());
  const std::vector<glm::dvec3> normals = referenceNormals(64);
  const auto irr = [&](const LightSet& s) {
    std::vector<glm::dvec3> out;
    for (const glm::dvec3& n : normals) {
      double y = 0.0;
      for (std::size_t i = 0; i < s.size(); ++i) {
        const glm::dvec3 c(s.rgb[i]);
        y += luminance(c.x, c.y, c.z) * std::max(0.0, glm::dot(n, glm::dvec3(s.direction[i])));
      }
      out.emplace_back(y);
    }
    return out;
  };
  const std::vector<glm::dvec3> full = irr(*lists.back());
  for (std::size_t k = 0; k < lists.size(); ++k)
    EXPECT_NEAR(e[k], relativeRmse(irr(*lists[k]), full), 1e-6) << k;
  EXPECT_TRUE(levelErrors({}).empty());
}

// Schema 1.1 streams (everything before levels): the seed corpus was written by 1.0/1.1
// encoders, and a message stripped of every 1.2 field decodes as the layer it was.
TEST(WireLevels, SchemaOneOneMessagesStillDecode) {
  const std::filesystem::path dir = std::filesystem::path(LS_SOURCE_DIR) / "fuzz" / "corpus";
  int layers = 0, infos = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    std::ifstream in(entry.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string bytes = ss.str();
    const std::string name = entry.path().filename().string();
    if (name.find("layer") != std::string::npos) {
      Result<DecodedLayer> l = decodeLayer(bytes);
      ASSERT_TRUE(l.ok()) << name << ": " << l.error();
      EXPECT_FALSE(l->isLevel) << name;
      EXPECT_FALSE(l->meta.sh.has_value()) << name;
      ++layers;
    } else if (name == "info.bin") {
      Result<StreamInfoData> info = decodeStreamInfo(bytesOf(bytes));
      ASSERT_TRUE(info.ok()) << info.error();
      EXPECT_TRUE(info->levels.empty());
      EXPECT_EQ(info->layerBoundaries, layerBoundaries(info->lightCount));
      ++infos;
    }
  }
  EXPECT_GE(layers, 10);
  EXPECT_EQ(infos, 1);

  // A 1.2 stream stripped to 1.1 goes through the receiver as before
  MemorySink sink;
  FakeClock clock;
  StreamWriterOptions wo = writerOptions(clock, true, false);
  StreamWriter w(sink, wo);
  const LightSet lights = test::spreadLights(100, 2.0f);
  ASSERT_TRUE(w.writeFrame(lights, 3).ok());
  FrameReceiverOptions ro;
  ro.stream = "cam";
  FrameReceiver r(ro);
  for (MemorySink::Message& msg : sink.messages) {
    const TopicParts parts = parseTopic(msg.topic);
    if (parts.kind == TopicKind::kLayer) {
      pb::LightFrame f;
      ASSERT_TRUE(f.ParseFromString(msg.payload));
      f.set_schema_minor(1);
      f.clear_list();
      f.clear_stream_light_count();
      f.clear_sh_half();
      f.clear_sh_scale();
      msg.payload = f.SerializeAsString();
    } else if (parts.kind == TopicKind::kInfo) {
      pb::StreamInfo i;
      ASSERT_TRUE(i.ParseFromString(msg.payload));
      i.set_schema_minor(1);
      i.clear_level_counts();
      i.clear_level_error();
      i.clear_level_weighting();
      msg.payload = i.SerializeAsString();
    }
  }
  feedAll(r, sink);
  std::optional<ReceivedFrame> f = r.take();
  ASSERT_TRUE(f) << r.stats().describeRejections();
  EXPECT_EQ(f->lights.size(), 100u);
  EXPECT_FALSE(f->sh().has_value());
  EXPECT_EQ(r.stats().rejectedTotal(), 0u);
}

TEST(WireLevels, MalformedLevelMessagesAreRejectedAndCounted) {
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  FrameProcessor proc(cellOptions(216));
  const FrameLights& frame = proc.process(map, 5);
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, writerOptions(clock, false, true));
  ASSERT_TRUE(w.writeFrame(frame).ok());
  const std::string good = sink.messages[2].payload;  // level 1 (24 lights)
  ASSERT_EQ(sink.messages[2].topic, topicForLevel("cam", 1));
  pb::LightFrame base;
  ASSERT_TRUE(base.ParseFromString(good));
  const auto edit = [&](const std::function<void(pb::LightFrame&)>& f) {
    pb::LightFrame m = base;
    f(m);
    return m.SerializeAsString();
  };
  // Each of these fails decodeLayer with one line
  const std::vector<std::pair<const char*, std::string>> bad = {
      {"unknown list kind", edit([](pb::LightFrame& m) { m.set_list(static_cast<pb::LightList>(7)); })},
      {"level count", edit([](pb::LightFrame& m) { m.set_layer_count(9); })},
      {"level 9 of", edit([](pb::LightFrame& m) { m.set_layer(9); })},
      {"level 1 of 25 lights", edit([](pb::LightFrame& m) { m.set_light_count(25); })},
      {"stream light count", edit([](pb::LightFrame& m) { m.set_stream_light_count(1u << 21); })},
      {"holds lights", edit([](pb::LightFrame& m) { m.set_first_light(8); })},
      {"layer_error of a level", edit([](pb::LightFrame& m) { m.add_layer_error(0.1f); })},
      {"sh_half of", edit([](pb::LightFrame& m) { m.set_sh_half("abc"); })},
      {"SH ambient not finite", edit([](pb::LightFrame& m) {
         std::string h = m.sh_half();
         h[0] = '\x00';
         h[1] = '\x7e';  // a NaN half
         m.set_sh_half(h);
       })},
      {"SH ambient not finite", edit([](pb::LightFrame& m) { m.set_sh_scale(3.0f); })},
      {"stream light count in a layer", edit([](pb::LightFrame& m) { m.set_list(pb::LIGHT_LIST_LAYER); })},
  };
  for (const auto& [what, bytes] : bad) {
    Result<DecodedLayer> l = decodeLayer(bytes);
    ASSERT_FALSE(l.ok()) << what;
    EXPECT_NE(l.error().find(what), std::string::npos) << l.error();
    EXPECT_EQ(l.error().find('\n'), std::string::npos);
  }
  // Every truncation of a level is refused or decodes to a valid level (never a crash)
  for (std::size_t n = 0; n < good.size(); ++n) {
    Result<DecodedLayer> l = decodeLayer(std::string_view(good).substr(0, n));
    if (l.ok()) {
      EXPECT_TRUE(l->lights.size() == 24u || !l->isLevel);
    }
  }

  // The receiver counts each kind of refusal, and the valid level still comes through
  FrameReceiverOptions o = cellsReceiver();
  o.budget.level = 1;
  FrameReceiver r(o);
  r.feed(topicForLevel("cam", 1), bytesOf(good), 0);  // before StreamInfo
  feedAll(r, sink);
  ASSERT_TRUE(r.take());
  const auto count = [&](RejectReason why) {
    return r.stats().rejected[static_cast<std::size_t>(why)];
  };
  EXPECT_EQ(count(RejectReason::kNoInfo), 1u);
  for (const auto& [what, bytes] : bad) r.feed(topicForLevel("cam", 1), bytesOf(bytes), 0);
  EXPECT_EQ(count(RejectReason::kMalformed), bad.size());
  // A level on another level's topic, on a layer topic, a layer on a level topic, another
  // stream's level, a level of a stream of another light count
  r.feed(topicForLevel("cam", 2), bytesOf(good), 0);
  r.feed(topicForLayer("cam", 1), bytesOf(good), 0);
  MemorySink layers;
  StreamWriter lw(layers, writerOptions(clock, true, false));
  ASSERT_TRUE(lw.writeFrame(frame.lights, 0).ok());
  r.feed(topicForLevel("cam", 1), bytesOf(layers.messages[2].payload), 0);
  EXPECT_EQ(count(RejectReason::kWrongLayer), 3u);
  FrameMeta other;
  other.streamId = "other";
  Result<EncodedLayer> foreign = encodeLevel(frame.levels[1].lights, 1, 216, 0.1f, other);
  ASSERT_TRUE(foreign.ok());
  r.feed(topicForLevel("cam", 1), bytesOf(foreign->bytes), 0);
  EXPECT_EQ(count(RejectReason::kWrongStream), 1u);
  FrameMeta same;
  same.streamId = "cam";
  same.sequence = 1;
  Result<EncodedLayer> resized = encodeLevel(frame.levels[1].lights, 1, 72, 0.1f, same);
  ASSERT_TRUE(resized.ok());
  r.feed(topicForLevel("cam", 1), bytesOf(resized->bytes), 0);
  EXPECT_EQ(count(RejectReason::kInconsistent), 1u);
  const std::uint64_t before = r.stats().rejectedTotal();
  EXPECT_EQ(before, 1u + bad.size() + 3u + 1u + 1u);
  EXPECT_FALSE(r.take());  // nothing refused got through
  // A level is never part of a layered frame: the assembler refuses it
  FrameAssembler assembler;
  Result<DecodedLayer> asLayer = decodeLayer(good);
  ASSERT_TRUE(asLayer.ok());
  EXPECT_EQ(assembler.add(std::move(asLayer.value())), FrameAssembler::AddResult::Inconsistent);
  EXPECT_FALSE(assembler.frame());
  // The encoder refuses levels that do not fit their stream
  EXPECT_FALSE(encodeLevel(frame.levels[1].lights, 2, 216, 0.0f, same).ok());
  EXPECT_FALSE(encodeLevel(frame.levels[1].lights, -1, 216, 0.0f, same).ok());
  EXPECT_FALSE(encodeLevel(frame.levels[1].lights, 1, 2u << 20, 0.0f, same).ok());
  // A writer given levels that are not the layer cuts writes nothing
  FrameLights wrong = frame;
  wrong.levels.pop_back();
  const std::size_t written = sink.messages.size();
  EXPECT_FALSE(w.writeFrame(wrong).ok());
  EXPECT_EQ(sink.messages.size(), written);
}

TEST(WireLevels, MalformedStreamInfoLevelsAreRejected) {
  StreamInfoData info;
  info.streamId = "cam";
  info.lightCount = 216;
  info.levels = layerBoundaries(216);
  info.levelError = {0.3f, 0.1f, 0.05f, 0.0f};
  info.levelWeighting = "cells";
  Result<StreamInfoData> ok = decodeStreamInfo(bytesOf(encodeStreamInfo(info)));
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_EQ(ok->levels, info.levels);
  EXPECT_EQ(ok->levelError, info.levelError);
  EXPECT_EQ(ok->levelWeighting, "cells");
  const auto fails = [](StreamInfoData i, const char* what) {
    Result<StreamInfoData> r = decodeStreamInfo(bytesOf(encodeStreamInfo(i)));
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_NE(r.error().find(what), std::string::npos) << r.error();
  };
  StreamInfoData i = info;
  i.levels = {8, 24, 72};
  fails(i, "level light counts do not match");
  i = info;
  i.levels.clear();
  i.levelError.clear();
  fails(i, "neither layers nor levels");
  i = info;
  i.levelError = {0.1f};
  fails(i, "one value per level");
  i = info;
  i.levelError[1] = NAN;
  fails(i, "level error not finite");
  i = info;
  i.levelWeighting = "a\nb";
  fails(i, "control characters");
}

// Schema 1.5: each cell level light's angular extent rides in the level message (one u8 per
// light), decodes within the quantisation bound and reaches the frame the receiver delivers; a
// 1.4 message (no field) reads as unknown extents; a light_extent of the wrong size is refused
// under its own reason.
TEST(WireLevels, ExtentsTravelWithTheLevelsWithinTheQuantisationBound) {
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  FrameProcessor proc(cellOptions());
  const FrameLights& frame = proc.process(map, 5);
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, writerOptions(clock, false, true));
  ASSERT_TRUE(w.writeFrame(frame).ok());
  for (std::size_t k = 0; k < frame.levels.size(); ++k) {
    const LightLevel& want = frame.levels[k];
    ASSERT_EQ(want.extent.size(), want.lights.size());
    FrameReceiverOptions o = cellsReceiver();
    o.budget.level = static_cast<int>(k);
    FrameReceiver r(o);
    feedAll(r, sink);
    std::optional<ReceivedFrame> got = r.take();
    ASSERT_TRUE(got) << r.stats().describeRejections();
    ASSERT_EQ(got->extents.size(), want.lights.size());
    for (std::size_t i = 0; i < want.extent.size(); ++i) {
      const double a = std::min<double>(want.extent[i], kMaxExtent);
      const double q = 255.0 * std::sqrt(a / kMaxExtent);  // the exact code
      EXPECT_NEAR(got->extents[i], a, kMaxExtent * (q + 1.25) / (255.0 * 255.0)) << k << " " << i;
    }
  }
  // Bytes per light of a level with and without its extents: one more byte each, plus the
  // field's tag and length
  for (std::size_t k = 0; k < frame.levels.size(); ++k) {
    const LightLevel& l = frame.levels[k];
    FrameMeta meta;
    meta.streamId = "cam";
    Result<EncodedLayer> with = encodeLevel(l.lights, static_cast<int>(k), kN, 0.0f, meta, l.extent);
    Result<EncodedLayer> without = encodeLevel(l.lights, static_cast<int>(k), kN, 0.0f, meta);
    ASSERT_TRUE(with.ok() && without.ok());
    const std::size_t n = l.lights.size();
    EXPECT_GE(with->bytes.size(), without->bytes.size() + n + 2);
    EXPECT_LE(with->bytes.size(), without->bytes.size() + n + 4);
    std::printf("level %zu (%zu lights): %zu -> %zu bytes, %.2f -> %.2f bytes per light\n", k, n,
                without->bytes.size(), with->bytes.size(),
                static_cast<double>(without->bytes.size()) / static_cast<double>(n),
                static_cast<double>(with->bytes.size()) / static_cast<double>(n));
    Result<DecodedLayer> d = decodeLayer(without->bytes);
    ASSERT_TRUE(d.ok());
    EXPECT_TRUE(d->extents.empty());
  }
  // Extents of another count than the lights: the encoder refuses them
  FrameMeta meta;
  meta.streamId = "cam";
  const std::vector<float> short1(frame.levels[1].lights.size() - 1, 0.1f);
  EXPECT_FALSE(encodeLevel(frame.levels[1].lights, 1, kN, 0.0f, meta, short1).ok());

  const std::string good = sink.messages[2].payload;  // level 1 (24 lights)
  ASSERT_EQ(sink.messages[2].topic, topicForLevel("cam", 1));
  pb::LightFrame base;
  ASSERT_TRUE(base.ParseFromString(good));
  ASSERT_EQ(base.schema_minor(), 5u);
  ASSERT_EQ(base.light_extent().size(), 24u);
  // A 1.4 level: no light_extent; it reads as before, with unknown extents
  {
    pb::LightFrame old = base;
    old.set_schema_minor(4);
    old.clear_light_extent();
    FrameReceiverOptions o = cellsReceiver();
    o.budget.level = 1;
    FrameReceiver r(o);
    r.feed(sink.messages[0].topic, bytesOf(sink.messages[0].payload), 0);  // StreamInfo
    r.feed(topicForLevel("cam", 1), bytesOf(old.SerializeAsString()), 0);
    std::optional<ReceivedFrame> got = r.take();
    ASSERT_TRUE(got) << r.stats().describeRejections();
    EXPECT_EQ(got->lights.size(), 24u);
    EXPECT_TRUE(got->extents.empty());
  }
  // Sizes other than 0 and the light count, and any light_extent in a layer: refused
  const auto sized = [&](std::size_t bytes) {
    pb::LightFrame m = base;
    m.set_light_extent(std::string(bytes, '\x10'));
    return m.SerializeAsString();
  };
  FrameReceiverOptions o = cellsReceiver();
  o.budget.level = 1;
  FrameReceiver r(o);
  r.feed(sink.messages[0].topic, bytesOf(sink.messages[0].payload), 0);
  for (const std::size_t bytes : {std::size_t{1}, std::size_t{23}, std::size_t{25}, std::size_t{648}}) {
    const std::string msg = sized(bytes);
    Result<DecodedLayer> d = decodeLayer(msg);
    ASSERT_FALSE(d.ok()) << bytes;
    EXPECT_NE(d.error().find(kExtentSizeError), std::string::npos) << d.error();
    r.feed(topicForLevel("cam", 1), bytesOf(msg), 0);
  }
  MemorySink layers;
  StreamWriter lw(layers, writerOptions(clock, true, false));
  ASSERT_TRUE(lw.writeFrame(frame.lights, 0).ok());
  pb::LightFrame layer0;
  ASSERT_TRUE(layer0.ParseFromString(layers.messages[1].payload));
  ASSERT_EQ(layer0.list(), pb::LIGHT_LIST_LAYER);
  EXPECT_TRUE(layer0.light_extent().empty());  // layers never carry extents
  layer0.set_light_extent(std::string(layer0.layer_light_count(), '\x01'));
  Result<DecodedLayer> asLayer = decodeLayer(layer0.SerializeAsString());
  ASSERT_FALSE(asLayer.ok());
  EXPECT_NE(asLayer.error().find(kExtentSizeError), std::string::npos) << asLayer.error();
  EXPECT_EQ(r.stats().rejected[static_cast<std::size_t>(RejectReason::kExtentSize)], 4u);
  EXPECT_EQ(r.stats().rejectedTotal(), 4u);
  EXPECT_NE(r.stats().describeRejections().find(rejectReasonName(RejectReason::kExtentSize)),
            std::string::npos);
  EXPECT_FALSE(r.take());
  // The good level still comes through
  r.feed(topicForLevel("cam", 1), bytesOf(good), 0);
  std::optional<ReceivedFrame> got = r.take();
  ASSERT_TRUE(got);
  EXPECT_EQ(got->extents.size(), 24u);
}

}  // namespace
}  // namespace ls::wire
