// StreamClient (common/net/src/stream_client.cpp): layer choice by budget, the mailbox, gaps,
// and a restarted server, over inproc:// with real wire-format frames.
#include "ls/net/stream_client.h"

#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "ls/core/mapping.h"
#include "ls/net/publisher.h"
#include "ls/wire/frame.h"
#include "net/net_test_util.h"
#include "wire/test_lights.h"

namespace ls::net {
namespace {

using namespace std::chrono_literals;


struct Server {
  std::unique_ptr<Publisher> pub;
  wire::StreamInfoData info;
  explicit Server(const std::string& endpoint, std::size_t n) {
    auto bound = Publisher::bind(test::testContext(), endpoint);
    EXPECT_TRUE(bound.ok()) << bound.error();
    pub = std::move(bound.value());
    info.lightCount = n;
    info.layerBoundaries = wire::layerBoundaries(n);
    info.fps = 21.0f;
    pub->publish(wire::topicForInfo("default"), wire::encodeStreamInfo(info));
  }
  void frame(std::uint64_t seq, const LightSet& lights) {
    wire::FrameMeta meta;
    meta.sequence = seq;
    Result<std::vector<wire::EncodedLayer>> layers = wire::encodeFrame(lights, meta);
    ASSERT_TRUE(layers.ok()) << layers.error();
    for (const auto& l : layers.value()) pub->publish(l.topic, l.bytes);
  }
};

// Polls until a frame comes (the subscription handshake takes a moment on inproc too).
std::optional<ClientFrame> waitFrame(StreamClient& c, Server& s, std::uint64_t seq,
                                     const LightSet& lights) {
  for (int k = 0; k < 200; ++k) {
    s.pub->pump();
    if (c.info()) s.frame(seq, lights);
    if (auto f = c.poll(10ms)) return f;
  }
  return std::nullopt;
}

TEST(StreamClient, LightBudgetGivesExactlyThoseLightsRescaled) {
  Server server("inproc://ls-client-budget", 648);
  StreamClientOptions o;
  o.budget.lights = 100;
  auto client = StreamClient::connect(test::testContext(), "inproc://ls-client-budget", o);
  ASSERT_TRUE(client.ok()) << client.error();
  const LightSet lights = ls::test::spreadLights(648);
  std::optional<ClientFrame> f = waitFrame(*client.value(), server, 1, lights);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(client.value()->layers(), 4);  // 8, 24, 72, 216 cover 100
  ASSERT_EQ(f->lights.size(), 100u);
  EXPECT_EQ(f->lightCount, 648u);
  // The prefix rescaled by N / n carries the frame's power (to quantisation).
  const glm::dvec3 p = f->lights.totalRgb(), total = lights.totalRgb();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(p[c], total[c], 2e-3 * total[c]);
}

TEST(StreamClient, ByteRateBudgetChoosesTheLayersThatFit) {
  wire::StreamInfoData info;
  info.lightCount = 1944;
  info.layerBoundaries = wire::layerBoundaries(1944);
  info.fps = 30.0f;
  const double two = StreamClient::estimateBytesPerSecond(info, 2);
  const double three = StreamClient::estimateBytesPerSecond(info, 3);
  ASSERT_LT(two, three);
  Server server("inproc://ls-client-rate", 1944);
  server.info = info;
  server.pub->publish(wire::topicForInfo("default"), wire::encodeStreamInfo(info));
  StreamClientOptions o;
  o.budget.bytesPerSecond = 0.5 * (two + three);
  auto client = StreamClient::connect(test::testContext(), "inproc://ls-client-rate", o);
  ASSERT_TRUE(client.ok());
  ASSERT_TRUE(waitFrame(*client.value(), server, 1, ls::test::spreadLights(1944)).has_value());
  EXPECT_EQ(client.value()->layers(), 2);
}

// The mailbox: frames that arrived while the node was busy are replaced by the newest one.
TEST(StreamClient, KeepsOnlyTheNewestCompleteFrameAndCountsTheRest) {
  Server server("inproc://ls-client-mailbox", 72);
  auto client = StreamClient::connect(test::testContext(), "inproc://ls-client-mailbox", {});
  ASSERT_TRUE(client.ok());
  const LightSet lights = ls::test::spreadLights(72);
  std::optional<ClientFrame> first = waitFrame(*client.value(), server, 10, lights);
  ASSERT_TRUE(first.has_value());
  const std::uint64_t base = first->meta.sequence;
  for (std::uint64_t s = base + 1; s <= base + 5; ++s) server.frame(s, lights);
  std::this_thread::sleep_for(50ms);
  std::optional<ClientFrame> f = client.value()->poll(100ms);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->meta.sequence, base + 5);
  EXPECT_EQ(client.value()->missedFrames(), 4u);
  EXPECT_FALSE(client.value()->poll(20ms).has_value());  // nothing newer
  // A restarted server counts from 0 again: the client follows.
  server.frame(0, lights);
  std::optional<ClientFrame> restarted = client.value()->poll(200ms);
  ASSERT_TRUE(restarted.has_value());
  EXPECT_EQ(restarted->meta.sequence, 0u);
}

// StreamInfo understates the frame rate (5 fps said, ~100 sent): the estimate lets in more
// layers than the budget allows, and the measured rate takes them away again.
TEST(StreamClient, ByteRateBudgetAdaptsToWhatArrives) {
  Server server("inproc://ls-client-adapt", 648);
  server.info.fps = 5.0f;
  server.pub->publish(wire::topicForInfo("default"), wire::encodeStreamInfo(server.info));
  StreamClientOptions o;
  o.budget.bytesPerSecond = 1.05 * StreamClient::estimateBytesPerSecond(server.info, 4);
  o.subscriber.rateWindowSeconds = 0.25;
  auto client = StreamClient::connect(test::testContext(), "inproc://ls-client-adapt", o);
  ASSERT_TRUE(client.ok());
  const LightSet lights = ls::test::spreadLights(648);
  ASSERT_TRUE(waitFrame(*client.value(), server, 1, lights).has_value());
  EXPECT_EQ(client.value()->layers(), 4);
  std::uint64_t seq = 2;
  const auto until = std::chrono::steady_clock::now() + 3s;
  while (std::chrono::steady_clock::now() < until) {  // ~100 frames per second
    server.frame(seq++, lights);
    std::this_thread::sleep_for(10ms);
    client.value()->poll(0ms);
  }
  // At ~100 Hz even layer 0 (~17 kB/s) exceeds the ~9 kB/s budget: the client is down to the
  // one layer it always keeps, and takes exactly its 8 lights.
  EXPECT_EQ(client.value()->layers(), 1);
  server.frame(seq++, lights);
  std::optional<ClientFrame> f;
  for (int k = 0; k < 50 && !f; ++k) {
    server.frame(seq++, lights);
    f = client.value()->poll(10ms);
  }
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->lights.size(), 8u);
}

TEST(StreamClient, SilenceIsDetected) {
  Server server("inproc://ls-client-silence", 8);
  StreamClientOptions o;
  o.silence = 150ms;
  auto client = StreamClient::connect(test::testContext(), "inproc://ls-client-silence", o);
  ASSERT_TRUE(client.ok());
  ASSERT_TRUE(waitFrame(*client.value(), server, 1, ls::test::spreadLights(8)).has_value());
  EXPECT_FALSE(client.value()->serverSilent());
  std::this_thread::sleep_for(300ms);
  client.value()->poll(0ms);
  EXPECT_TRUE(client.value()->serverSilent());
}

TEST(StreamClient, BadStreamIdIsAnError) {
  StreamClientOptions o;
  o.stream = "no spaces/please";
  EXPECT_FALSE(StreamClient::connect(test::testContext(), "inproc://ls-client-bad", o).ok());
}

}  // namespace
}  // namespace ls::net
