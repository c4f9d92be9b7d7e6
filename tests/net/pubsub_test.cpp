// Publisher -> Subscriber: delivery, layer filtering at the sender, slow subscribers,
// late joiners (last-value cache), server restarts, heartbeats and rate estimates.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>
#include <zmq.hpp>

#include "ls/net/internal/zmq_context.h"
#include "ls/net/publisher.h"
#include "ls/net/subscriber.h"
#include "ls/wire/topic.h"
#include "net/net_test_util.h"

namespace ls::net {
namespace {

using namespace ls::net::test;
using std::chrono::duration;
using std::chrono::microseconds;

std::unique_ptr<Publisher> bindOrDie(const std::string& endpoint, PublisherOptions o = {}) {
  auto pub = Publisher::bind(testContext(), endpoint, std::move(o));
  EXPECT_TRUE(pub.ok()) << (pub.ok() ? "" : pub.error());
  return pub.ok() ? std::move(pub.value()) : nullptr;
}

std::unique_ptr<Subscriber> connectOrDie(const std::string& endpoint, SubscriberOptions o = {}) {
  auto sub = Subscriber::connect(testContext(), endpoint, std::move(o));
  EXPECT_TRUE(sub.ok()) << (sub.ok() ? "" : sub.error());
  return sub.ok() ? std::move(sub.value()) : nullptr;
}

class Delivery : public ::testing::TestWithParam<std::string> {};

TEST_P(Delivery, PayloadsArriveIntactAndInOrder) {
  auto pub = bindOrDie(GetParam());
  ASSERT_TRUE(pub);
  auto sub = connectOrDie(pub->endpoint());
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForStream("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));

  // 500 messages of sizes 0..~4 KB, including the 8-byte minimum and an empty topic's layer.
  constexpr int kCount = 500;
  auto sizeOf = [](int i) { return static_cast<std::size_t>((i * 397) % 4100); };
  for (int i = 0; i < kCount; ++i)
    ASSERT_TRUE(pub->publish(wire::topicForLayer("s", i % 3),
                             makePayload(static_cast<std::uint64_t>(i), sizeOf(i))));
  for (int i = 0; i < kCount; ++i) {
    auto m = sub->receive(milliseconds(2000));
    ASSERT_TRUE(m.has_value()) << "message " << i << " missing";
    EXPECT_EQ(m->topic, wire::topicForLayer("s", i % 3));
    EXPECT_EQ(payloadSeq(m->payload), static_cast<std::uint64_t>(i));
    EXPECT_TRUE(payloadIntact(m->payload, sizeOf(i))) << "message " << i;
  }
  EXPECT_FALSE(sub->receive(milliseconds(50)).has_value());
  EXPECT_EQ(pub->stats().messages, static_cast<std::uint64_t>(kCount));
  EXPECT_EQ(pub->stats().dropped, 0u);
  EXPECT_EQ(sub->received().messages, static_cast<std::uint64_t>(kCount));
  EXPECT_EQ(sub->received().bytes, pub->stats().bytes);
  EXPECT_EQ(sub->malformed(), 0u);
}

INSTANTIATE_TEST_SUITE_P(Transports, Delivery,
                         ::testing::Values("inproc://ls-pubsub-delivery", "tcp://127.0.0.1:*"));

TEST(PubSub, BindErrorsAreValues) {
  auto bad = Publisher::bind(testContext(), "nonsense://x");
  EXPECT_FALSE(bad.ok());
  EXPECT_FALSE(bad.error().empty());
  auto first = bindOrDie("inproc://ls-pubsub-twice");
  auto second = Publisher::bind(testContext(), "inproc://ls-pubsub-twice");
  EXPECT_FALSE(second.ok());
  auto sub = Subscriber::connect(testContext(), "nonsense://x");
  EXPECT_FALSE(sub.ok());
}

// Layer filtering proven by bytes. A raw XSUB "tap" does no filtering of its own, so what it
// receives is exactly what the publisher put on its tcp connection.
TEST(PubSub, LayerFilteringSavesTheBytesOfUnsubscribedLayers) {
  auto pub = bindOrDie("tcp://127.0.0.1:*");
  ASSERT_TRUE(pub);
  auto low = connectOrDie(pub->endpoint());   // layers 0..1
  auto all = connectOrDie(pub->endpoint());   // the whole stream
  ASSERT_TRUE(low && all);
  ASSERT_TRUE(low->subscribe(wire::topicForLayer("s", 0)).ok());
  ASSERT_TRUE(low->subscribe(wire::topicForLayer("s", 1)).ok());
  ASSERT_TRUE(all->subscribe(wire::topicForStream("s")).ok());
  zmq::socket_t tap(internal::zmqContext(testContext()), zmq::socket_type::xsub);
  tap.set(zmq::sockopt::linger, 0);
  tap.connect(pub->endpoint());
  for (int k : {0, 1}) {
    const std::string sub = "\x01" + wire::topicForLayer("s", k);
    tap.send(zmq::buffer(sub));
  }
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 5; }));

  // 40 frames x 12 layers; layers grow x3 up to layer 5, then 100 bytes (layers 10, 11 test
  // that a layer-1 subscription does not match them).
  constexpr int kFrames = 40;
  constexpr int kLayers = 12;
  std::uint64_t seq = 0;
  for (int f = 0; f < kFrames; ++f)
    for (int k = 0; k < kLayers; ++k) {
      const std::size_t size = k < 6 ? 48u * static_cast<std::size_t>(std::pow(3, k)) : 100;
      ASSERT_TRUE(pub->publish(wire::topicForLayer("s", k), makePayload(seq++, size)));
    }
  const std::uint64_t wanted = pub->sent(wire::topicForLayer("s", 0)).bytes +
                               pub->sent(wire::topicForLayer("s", 1)).bytes;
  const std::uint64_t total = pub->sent(wire::topicForStream("s")).bytes;

  std::uint64_t tapBytes = 0;
  std::uint64_t tapMessages = 0;
  const auto deadline = Clock::now() + milliseconds(3000);
  bool lowDone = false, allDone = false;
  while (Clock::now() < deadline && !(lowDone && allDone && tapBytes >= wanted)) {
    if (!lowDone) lowDone = !low->receive(milliseconds(1)) && low->received().bytes >= wanted;
    if (!allDone) allDone = !all->receive(milliseconds(1)) && all->received().bytes >= total;
    zmq::message_t part;
    while (tap.recv(part, zmq::recv_flags::dontwait)) {
      tapBytes += part.size();
      if (!part.more()) ++tapMessages;
    }
  }
  // A little longer, to catch anything that should not have come.
  while (low->receive(milliseconds(30))) {
  }
  zmq::message_t part;
  while (tap.recv(part, zmq::recv_flags::dontwait)) tapBytes += part.size();

  EXPECT_EQ(low->received().bytes, wanted);
  EXPECT_EQ(low->received(wire::topicForLayer("s", 0)).messages, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(low->received(wire::topicForLayer("s", 1)).messages, static_cast<std::uint64_t>(kFrames));
  for (int k = 2; k < kLayers; ++k)
    EXPECT_EQ(low->received(wire::topicForLayer("s", k)).bytes, 0u) << "layer " << k;
  EXPECT_EQ(tapBytes, wanted) << "the publisher sent unsubscribed layers on the wire";
  EXPECT_EQ(tapMessages, static_cast<std::uint64_t>(2 * kFrames));
  EXPECT_EQ(all->received().bytes, total);
  EXPECT_LT(wanted * 20, total);  // the filter saves most of the stream here
}

// A subscriber that stops reading blocks neither the publisher nor a subscriber that keeps
// reading: the stalled pipe hits its high-water mark and PUB skips it, while the reader gets
// every message in order. How much time publish() takes meanwhile is a timing, measured by
// bench/net/net_bench.cpp (BM_PublishWithStalledSubscriber), not asserted under ctest -j.
TEST(PubSub, StalledSubscriberBlocksNobody) {
  PublisherOptions po;
  po.sendHighWaterMark = 200;
  auto pub = bindOrDie("tcp://127.0.0.1:*", po);
  ASSERT_TRUE(pub);
  SubscriberOptions so;
  so.receiveHighWaterMark = 5000;  // the reader never needs to drop
  auto reader = connectOrDie(pub->endpoint(), so);
  so.receiveHighWaterMark = 100;
  auto staller = connectOrDie(pub->endpoint(), so);
  ASSERT_TRUE(reader && staller);
  ASSERT_TRUE(reader->subscribe("").ok());
  ASSERT_TRUE(staller->subscribe("").ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 2; }));

  constexpr std::size_t kSize = 32 * 1024;
  constexpr auto kPeriod = milliseconds(2);
  constexpr auto kPhase1 = milliseconds(800);   // both read
  constexpr auto kPhase2 = milliseconds(2500);  // the staller stops reading
  std::atomic<bool> stop{false};
  std::atomic<bool> stall{false};
  std::vector<std::uint64_t> readerSeqs;
  std::uint64_t stallerCount = 0;
  std::thread readerThread([&] {
    while (!stop) {
      if (auto m = reader->receive(milliseconds(5))) readerSeqs.push_back(payloadSeq(m->payload));
    }
    while (auto m = reader->receive(milliseconds(200))) readerSeqs.push_back(payloadSeq(m->payload));
  });
  std::thread stallerThread([&] {
    while (!stop) {
      if (stall) {
        std::this_thread::sleep_for(milliseconds(5));
        continue;
      }
      if (staller->receive(milliseconds(5))) ++stallerCount;
    }
  });

  double worst = 0.0;
  std::uint64_t seq = 0;
  const auto start = Clock::now();
  auto next = start;
  for (;;) {
    const auto now = Clock::now();
    if (now - start > kPhase1 + kPhase2) break;
    stall = now - start > kPhase1;
    const std::vector<std::uint8_t> payload = makePayload(seq, kSize);
    const auto t0 = Clock::now();
    const bool ok = pub->publish(wire::topicForLayer("s", 0), payload);
    const double us = duration<double, std::micro>(Clock::now() - t0).count();
    ASSERT_TRUE(ok);
    ++seq;
    worst = std::max(worst, us);
    next += kPeriod;
    std::this_thread::sleep_until(next);
  }
  stop = true;
  readerThread.join();
  stallerThread.join();

  std::printf("publish() worst %.1f us; staller got %llu of %llu\n", worst,
              static_cast<unsigned long long>(stallerCount), static_cast<unsigned long long>(seq));
  // The loop ran to its end: publish() never waited for the staller (a blocking PUB would hang
  // here for good, not be slow). The staller really hit its high-water mark (else the test
  // proved nothing)...
  EXPECT_LT(stallerCount, seq);
  // ...and the reader lost nothing, in order.
  ASSERT_EQ(readerSeqs.size(), seq);
  for (std::size_t i = 0; i < readerSeqs.size(); ++i) ASSERT_EQ(readerSeqs[i], i);
}

// A late joiner gets the info topic's last value (published once, long before it joined: only
// the publisher's cache can deliver it) and the running stream's layers. How fast (the target is
// two frame periods at 21 Hz) is a timing: bench/net/net_bench.cpp (BM_LateJoin) measures it.
TEST(PubSub, LateJoinerGetsTheCachedInfo) {
  auto pub = bindOrDie("tcp://127.0.0.1:*");
  ASSERT_TRUE(pub);
  constexpr auto kPeriod = microseconds(47619);
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> framesOut{0};
  const std::string endpoint = pub->endpoint();
  std::thread server([&] {
    ASSERT_TRUE(pub->publish(wire::topicForInfo("s"), makePayload(7, 300)));
    ASSERT_TRUE(pub->publish(wire::topicForInfo("s"), makePayload(8, 300)));  // the newest one counts
    auto next = Clock::now();
    std::uint64_t frame = 100;
    while (!stop) {
      for (int k = 0; k < 3; ++k) pub->publish(wire::topicForLayer("s", k), makePayload(frame, 500));
      framesOut = ++frame;
      next += kPeriod;
      // Serve subscriptions while waiting for the next frame.
      while (!stop && Clock::now() < next)
        pub->pump(std::chrono::duration_cast<milliseconds>(next - Clock::now()) +
                  milliseconds(1));
    }
  });
  std::this_thread::sleep_for(milliseconds(200));  // the stream runs; then a node joins

  const auto t0 = Clock::now();
  auto sub = connectOrDie(endpoint);
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForStream("s")).ok());
  std::optional<Message> info;
  std::optional<double> layer0Ms;
  while (Clock::now() - t0 < milliseconds(1000) && !(info && layer0Ms)) {
    auto m = sub->receive(milliseconds(5));
    if (!m) continue;
    if (m->topic == wire::topicForInfo("s") && !info) info = m;
    if (m->topic == wire::topicForLayer("s", 0) && !layer0Ms)
      layer0Ms = duration<double, std::milli>(Clock::now() - t0).count();
  }
  const double infoMs = duration<double, std::milli>(Clock::now() - t0).count();
  stop = true;
  server.join();
  ASSERT_TRUE(info.has_value());
  ASSERT_TRUE(layer0Ms.has_value());
  std::printf("late joiner: info and layer 0 within %.1f ms, layer 0 at %.1f ms\n", infoMs,
              *layer0Ms);
  EXPECT_EQ(payloadSeq(info->payload), 8u);
  EXPECT_TRUE(payloadIntact(info->payload, 300));
  EXPECT_GE(pub->stats().cacheResends, 1u);
}

TEST(PubSub, CacheResendGoesOnlyToCoveringPrefixes) {
  auto pub = bindOrDie("inproc://ls-pubsub-cache");
  ASSERT_TRUE(pub);
  ASSERT_TRUE(pub->publish(wire::topicForInfo("s"), makePayload(1, 64)));
  ASSERT_TRUE(pub->publish(wire::topicForStats("s"), makePayload(2, 64)));  // not sticky
  auto sub = connectOrDie(pub->endpoint());
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForHeartbeat("s")).ok());  // covers no sticky topic
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  EXPECT_FALSE(sub->receive(milliseconds(50)).has_value());
  EXPECT_EQ(pub->stats().cacheResends, 0u);
  ASSERT_TRUE(sub->subscribe(wire::topicForStream("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 2; }));
  auto m = sub->receive(milliseconds(500));
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->topic, wire::topicForInfo("s"));
  EXPECT_FALSE(sub->receive(milliseconds(50)).has_value());  // stats had no last value kept
  EXPECT_EQ(pub->stats().cacheResends, 1u);
  // Forgotten last values are not re-sent.
  pub->forgetLastValues(wire::topicForStream("s"));
  ASSERT_TRUE(sub->subscribe(wire::topicForInfo("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 3; }));
  EXPECT_FALSE(sub->receive(milliseconds(50)).has_value());
  EXPECT_EQ(pub->stats().cacheResends, 1u);
}

// After the server is destroyed and another binds the same tcp endpoint, the same Subscriber
// resumes (ZeroMQ reconnects and re-sends the subscriptions) within 5 s.
TEST(PubSub, ResumesAfterServerRestart) {
  auto pub = bindOrDie("tcp://127.0.0.1:*");
  ASSERT_TRUE(pub);
  const std::string endpoint = pub->endpoint();
  auto sub = connectOrDie(endpoint);
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForStream("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  ASSERT_TRUE(pub->publish(wire::topicForLayer("s", 0), makePayload(1, 100)));
  auto first = sub->receive(milliseconds(2000));
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(payloadSeq(first->payload), 1u);

  pub.reset();  // the server goes away
  auto t0 = Clock::now();
  std::unique_ptr<Publisher> restarted;
  while (!restarted && Clock::now() - t0 < milliseconds(5000)) {
    auto r = Publisher::bind(testContext(), endpoint);
    if (r.ok()) restarted = std::move(r.value());
    else std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_TRUE(restarted) << "cannot bind " << endpoint << " again";
  std::optional<Message> resumed;
  std::uint64_t seq = 1000;
  while (!resumed && Clock::now() - t0 < milliseconds(5000)) {
    restarted->pump(milliseconds(5));
    (void)restarted->publish(wire::topicForLayer("s", 0), makePayload(seq++, 100));
    resumed = sub->receive(milliseconds(20));
  }
  const double ms = duration<double, std::milli>(Clock::now() - t0).count();
  ASSERT_TRUE(resumed.has_value()) << "no message within 5 s of the restart";
  std::printf("resumed %.0f ms after the restart\n", ms);
  EXPECT_GE(payloadSeq(resumed->payload), 1000u);
  EXPECT_LT(ms, 5000.0);
}

TEST(PubSub, SilenceIsMeasuredFromTheLastHeartbeat) {
  auto pub = bindOrDie("inproc://ls-pubsub-hb", PublisherOptions{"cam", 1000, std::nullopt});
  ASSERT_TRUE(pub);
  auto sub = connectOrDie(pub->endpoint());
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForHeartbeat("cam")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(pub->heartbeat());
    auto m = sub->receive(milliseconds(500));
    ASSERT_TRUE(m.has_value());
    EXPECT_EQ(m->topic, wire::topicForHeartbeat("cam"));
    EXPECT_LT(sub->silentFor(), milliseconds(50));
    std::this_thread::sleep_for(milliseconds(10));
  }
  // The server falls silent: no message, and silentFor grows past the wait.
  EXPECT_FALSE(sub->receive(milliseconds(300)).has_value());
  EXPECT_GE(sub->silentFor(), milliseconds(300));
  EXPECT_EQ(pub->sent(wire::topicForHeartbeat("cam")).messages, 5u);
}

TEST(PubSub, BytesPerSecondTracksTheRate) {
  auto pub = bindOrDie("inproc://ls-pubsub-rate");
  ASSERT_TRUE(pub);
  SubscriberOptions so;
  so.rateWindowSeconds = 0.5;
  auto sub = connectOrDie(pub->endpoint(), so);
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe("").ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  EXPECT_EQ(sub->bytesPerSecond(), 0.0);
  // 2000-byte payloads every 10 ms for 0.8 s: ~200 kB/s.
  const std::string topic = wire::topicForLayer("s", 0);
  const auto start = Clock::now();
  auto next = start;
  while (Clock::now() - start < milliseconds(800)) {
    ASSERT_TRUE(pub->publish(topic, makePayload(0, 2000)));
    while (sub->receive(milliseconds(0))) {
    }
    next += milliseconds(10);
    std::this_thread::sleep_until(next);
  }
  while (sub->receive(milliseconds(0))) {
  }
  const double expected = static_cast<double>(2000 + topic.size()) / 0.010;
  const double rate = sub->bytesPerSecond();
  std::printf("bytes/s %.0f, expected ~%.0f\n", rate, expected);
  EXPECT_GT(rate, 0.6 * expected);
  EXPECT_LT(rate, 1.3 * expected);
  std::this_thread::sleep_for(milliseconds(600));  // the window empties
  EXPECT_EQ(sub->bytesPerSecond(), 0.0);
}

}  // namespace
}  // namespace ls::net
