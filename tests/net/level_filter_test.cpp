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

}  // namespace
}  // namespace ls::net
