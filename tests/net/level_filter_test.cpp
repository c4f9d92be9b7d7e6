// Light levels over ZeroMQ: a StreamClient that takes one level of a `serve --weights cells`
// stream receives no byte of the other levels, proved at the wire as PubSub's layer test does
// (a raw XSUB tap, which filters nothing itself, subscribed to the client's level receives
// exactly what the publisher put on its connection for that level), and the Stats message
// reaches the client through takeStats().
#include <gtest/gtest.h>

#include <zmq.hpp>

#include "core/warp_test_maps.h"
#include "ls/core/frame_processor.h"
#include "ls/net/internal/zmq_context.h"
#include "ls/net/publisher.h"
#include "ls/net/stream_client.h"
#include "ls/wire/stream_writer.h"
#include "ls/wire/topic.h"
#include "net/net_test_util.h"

#include "wire/cell_levels.h"

namespace ls::net {
namespace {

using namespace ls::net::test;

TEST(LevelFilter, AClientOfOneLevelReceivesNoByteOfTheOthers) {
  constexpr std::size_t kN = 648;  // levels 8, 24, 72, 216, 648
  auto bound = Publisher::bind(testContext(), "tcp://127.0.0.1:*");
  ASSERT_TRUE(bound.ok()) << bound.error();
  Publisher& pub = *bound.value();
  wire::StreamWriterOptions wo;
  wo.info.streamId = "s";
  wo.info.lightCount = kN;
  wo.info.fps = 20.0f;
  wo.layers = false;
  wo.levels = true;
  wire::StreamWriter writer(pub, wo);
  ASSERT_TRUE(writer.writeInfo());

  StreamClientOptions co;
  co.stream = "s";
  co.budget.weights = wire::StreamWeights::Cells;
  co.budget.lights = 72;
  auto connected = StreamClient::connect(testContext(), pub.endpoint(), co);
  ASSERT_TRUE(connected.ok()) << connected.error();
  StreamClient& client = *connected.value();
  const std::string level2 = wire::topicForLevel("s", 2);
  zmq::socket_t tap(internal::zmqContext(testContext()), zmq::socket_type::xsub);
  tap.set(zmq::sockopt::linger, 0);
  tap.connect(pub.endpoint());
  const std::string sub = "\x01" + level2;
  tap.send(zmq::buffer(sub));
  // The client takes StreamInfo from the cache, then subscribes to level 2: 4 + 1 subscriptions
  const auto deadline = Clock::now() + milliseconds(3000);
  while (Clock::now() < deadline && !(client.level() == 2 && pub.stats().subscriptions >= 5)) {
    pub.pump(milliseconds(5));
    (void)client.poll(milliseconds(5));
  }
  ASSERT_EQ(client.level(), 2) << client.choiceReason();
  ASSERT_TRUE(pumpUntil(pub, [&] { return pub.stats().subscriptions >= 5; }));
  EXPECT_NE(client.choiceReason().find("the largest level within 72 lights"), std::string::npos)
      << client.choiceReason();

  const FrameProcessorOptions po = ls::test::cellLevelOptions(kN);
  FrameProcessor proc(po);
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  constexpr int kFrames = 20;
  for (int f = 0; f < kFrames; ++f)
    ASSERT_TRUE(writer.writeFrame(proc.process(map, static_cast<std::uint64_t>(f))).ok());
  wire::StatsData stats;
  stats.streamId = "s";
  stats.sequence = kFrames - 1;
  stats.fps = 20.0f;
  stats.stages = {{"capture", 120.0, 300.0}, {"cells", 800.0, 950.0}, {"frame", 1000.0, 1400.0}};
  ASSERT_TRUE(writer.writeStats(stats));
  const std::uint64_t wanted = pub.sent(level2).bytes;
  ASSERT_GT(wanted, 0u);

  std::uint64_t tapBytes = 0, tapMessages = 0;
  std::optional<ClientFrame> last;
  std::optional<wire::StatsData> gotStats;
  const auto until = Clock::now() + milliseconds(3000);
  while (Clock::now() < until &&
         !(last && last->meta.sequence == kFrames - 1 && gotStats && tapBytes >= wanted)) {
    if (std::optional<ClientFrame> f = client.poll(milliseconds(1))) last = std::move(f);
    if (std::optional<wire::StatsData> s = client.takeStats()) gotStats = std::move(s);
    zmq::message_t part;
    while (tap.recv(part, zmq::recv_flags::dontwait)) {
      tapBytes += part.size();
      if (!part.more()) ++tapMessages;
    }
  }
  // A little longer, to catch anything that should not have come
  for (int k = 0; k < 5; ++k) (void)client.poll(milliseconds(10));
  zmq::message_t part;
  while (tap.recv(part, zmq::recv_flags::dontwait)) tapBytes += part.size();

  ASSERT_TRUE(last);
  EXPECT_EQ(last->lights.size(), 72u);
  EXPECT_EQ(last->level, 2);
  EXPECT_EQ(tapBytes, wanted) << "the publisher sent other levels on the wire";
  EXPECT_EQ(tapMessages, static_cast<std::uint64_t>(kFrames));
  const Subscriber& s = client.subscriber();
  EXPECT_EQ(s.received(level2).bytes, wanted);
  for (int k : {0, 1, 3, 4}) {
    EXPECT_EQ(s.received(wire::topicForLevel("s", k)).bytes, 0u) << "level " << k;
    EXPECT_GT(pub.sent(wire::topicForLevel("s", k)).bytes, 0u) << "level " << k;
  }
  EXPECT_EQ(s.received(wire::topicForStream("s") + "layer/").bytes, 0u);
  // The other levels were most of the stream
  EXPECT_LT(3 * wanted, pub.sent(wire::topicForStream("s") + "level/").bytes);
  EXPECT_EQ(client.receiver().stats().rejectedTotal(), 0u);

  // Stats: decoded once, handed out once, per-stage medians and p99 intact
  ASSERT_TRUE(gotStats);
  ASSERT_EQ(gotStats->stages.size(), 3u);
  EXPECT_EQ(gotStats->stages[1].name, "cells");
  EXPECT_EQ(gotStats->stages[1].medianUs, 800.0);
  EXPECT_EQ(gotStats->stages[1].p99Us, 950.0);
  EXPECT_FALSE(client.takeStats());
  ASSERT_TRUE(client.latestStats());
  EXPECT_EQ(client.latestStats()->sequence, static_cast<std::uint64_t>(kFrames - 1));
  EXPECT_NE(wire::describeStats(*gotStats).find("cells 800/950"), std::string::npos)
      << wire::describeStats(*gotStats);
}

TEST(LevelFilter, RequestLevelMovesTheSubscriptionWithoutAGapAndMeasuresItsBytes) {
  // StreamClient::requestLevel over ZeroMQ: every frame published comes out once, of the old
  // level until the new one's first frame, then of the new; the old level's topic stops
  // arriving; the new level's bytes/s are measured once it has been subscribed a whole window.
  constexpr std::size_t kN = 648;
  auto bound = Publisher::bind(testContext(), "tcp://127.0.0.1:*");
  ASSERT_TRUE(bound.ok()) << bound.error();
  Publisher& pub = *bound.value();
  wire::StreamWriterOptions wo;
  wo.info.streamId = "s";
  wo.info.lightCount = kN;
  wo.info.fps = 20.0f;
  wo.layers = false;
  wo.levels = true;
  wire::StreamWriter writer(pub, wo);
  ASSERT_TRUE(writer.writeInfo());
  StreamClientOptions co;
  co.stream = "s";
  co.budget.weights = wire::StreamWeights::Cells;
  co.budget.lights = 72;
  co.budget.adaptLevel = false;
  co.subscriber.rateWindowSeconds = 0.5;
  auto connected = StreamClient::connect(testContext(), pub.endpoint(), co);
  ASSERT_TRUE(connected.ok()) << connected.error();
  StreamClient& client = *connected.value();
  const auto deadline = Clock::now() + milliseconds(3000);
  while (Clock::now() < deadline && !(client.level() == 2 && pub.stats().subscriptions >= 4)) {
    pub.pump(milliseconds(5));
    (void)client.poll(milliseconds(5));
  }
  ASSERT_EQ(client.level(), 2) << client.choiceReason();
  FrameProcessor proc(ls::test::cellLevelOptions(kN));
  const PolarMap map = testmaps::sunSky(1.0, 0.4, 0.05, 5000.0);
  const FrameLights& frame = proc.process(map, 1);
  std::vector<ClientFrame> got;
  std::uint64_t level2AtSwitch = 0;
  // One frame every 50 ms (the stream's 20 fps), polled as it goes
  for (int f = 0; f < 40; ++f) {
    if (f == 10) {
      ASSERT_FALSE(client.requestLevel(7, "no such level"));
      ASSERT_TRUE(client.requestLevel(1, "test"));
      EXPECT_EQ(client.pendingLevel(), 1);
    }
    ASSERT_TRUE(writer.writeFrame(frame).ok());
    const auto next = Clock::now() + milliseconds(50);
    while (Clock::now() < next) {
      pub.pump(milliseconds(1));
      if (std::optional<ClientFrame> c = client.poll(milliseconds(1))) {
        if (c->level == 1 && level2AtSwitch == 0)
          level2AtSwitch = client.subscriber().received(wire::topicForLevel("s", 2)).bytes;
        got.push_back(std::move(*c));
      }
    }
  }
  ASSERT_GE(got.size(), 35u);
  EXPECT_EQ(client.level(), 1);
  EXPECT_EQ(client.pendingLevel(), -1);
  EXPECT_NE(client.choiceReason().find("test"), std::string::npos) << client.choiceReason();
  // Old level until the switch, then the new one; consecutive sequences, none missed
  bool switched = false;
  for (std::size_t i = 0; i < got.size(); ++i) {
    if (i > 0) {
      EXPECT_EQ(got[i].meta.sequence, got[i - 1].meta.sequence + 1) << i;
    }
    if (got[i].level == 1) switched = true;
    EXPECT_EQ(got[i].level, switched ? 1 : 2) << i;
    EXPECT_EQ(got[i].lights.size(), switched ? 24u : 72u) << i;
  }
  EXPECT_TRUE(switched);
  EXPECT_EQ(client.missedFrames(), 0u);
  EXPECT_EQ(client.receiver().stats().lostFrames, 0u);
  // Level 2 unsubscribed with the switch: at most the frames in flight came after it
  const std::uint64_t level2Bytes = client.subscriber().received(wire::topicForLevel("s", 2)).bytes;
  const TopicCounters sent2 = pub.sent(wire::topicForLevel("s", 2));
  ASSERT_GT(sent2.messages, 0u);
  const std::uint64_t level2Message = sent2.bytes / sent2.messages;
  EXPECT_LE(level2Bytes - level2AtSwitch, 2 * level2Message);
  // Measured: level 1's messages (topic + payload) at 20 a second
  const std::optional<double> measured = client.measuredLevelBytesPerSecond(1);
  ASSERT_TRUE(measured);
  const double perMessage = static_cast<double>(pub.sent(wire::topicForLevel("s", 1)).bytes) /
                            static_cast<double>(pub.sent(wire::topicForLevel("s", 1)).messages);
  EXPECT_NEAR(*measured, 20.0 * perMessage, 0.25 * 20.0 * perMessage);
  EXPECT_FALSE(client.measuredLevelBytesPerSecond(2));  // left
  EXPECT_FALSE(client.measuredLevelBytesPerSecond(3));  // never taken
}

}  // namespace
}  // namespace ls::net
