// Relay: two hops publisher -> relay1 -> relay2 -> subscribers; subscriptions travel upstream,
// so only subscribed layers cross each link; late joiners behind relays get the last value.
#include "ls/net/relay.h"

#include <gtest/gtest.h>

#include <thread>

#include "ls/net/publisher.h"
#include "ls/net/subscriber.h"
#include "ls/wire/topic.h"
#include "net/net_test_util.h"

namespace ls::net {
namespace {

using namespace ls::net::test;

TEST(Relay, SaysWhetherItRunsAndWhyItStopped) {
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*"));
  ASSERT_TRUE(pub);
  auto hop = take(Relay::start(testContext(), pub->endpoint(), "tcp://127.0.0.1:*"));
  ASSERT_TRUE(hop);
  EXPECT_TRUE(hop->running());
  EXPECT_TRUE(hop->endStatus().ok());
  hop->stop();
  EXPECT_FALSE(hop->running());
  EXPECT_TRUE(hop->endStatus().ok()) << hop->endStatus().error();  // stopped when asked
}

TEST(Relay, RefusesMalformedEndpointsWithTheReason) {
  auto r = Relay::start(testContext(), "tcp://127.0.0.1", "tcp://127.0.0.1:*");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().find("no port"), std::string::npos) << r.error();
  auto d = Relay::start(testContext(), "tcp://127.0.0.1:5", "tcp://127.0.0.1:70000");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("70000"), std::string::npos) << d.error();
}

TEST(Relay, TwoHopsCarryOnlySubscribedLayers) {
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*"));
  ASSERT_TRUE(pub);
  auto hop1 = take(Relay::start(testContext(), pub->endpoint(), "tcp://127.0.0.1:*"));
  ASSERT_TRUE(hop1);
  auto hop2 = take(Relay::start(testContext(), hop1->endpoint(), "tcp://127.0.0.1:*"));
  ASSERT_TRUE(hop2);
  auto sub = take(Subscriber::connect(testContext(), hop2->endpoint()));
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForLayer("s", 0)).ok());
  ASSERT_TRUE(sub->subscribe(wire::topicForLayer("s", 1)).ok());
  // Both subscriptions must reach the publisher through the two relays.
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 2; }));

  constexpr int kFrames = 30;
  constexpr int kLayers = 6;
  std::uint64_t seq = 0;
  for (int f = 0; f < kFrames; ++f)
    for (int k = 0; k < kLayers; ++k)
      ASSERT_TRUE(pub->publish(wire::topicForLayer("s", k), makePayload(seq++, 64u << (2 * k))));
  const std::uint64_t wanted =
      pub->sent(wire::topicForLayer("s", 0)).bytes + pub->sent(wire::topicForLayer("s", 1)).bytes;

  int got = 0;
  while (got < 2 * kFrames) {
    auto m = sub->receive(milliseconds(2000));
    ASSERT_TRUE(m.has_value()) << "only " << got << " messages arrived";
    EXPECT_TRUE(m->topic == wire::topicForLayer("s", 0) || m->topic == wire::topicForLayer("s", 1)) << m->topic;
    ++got;
  }
  EXPECT_FALSE(sub->receive(milliseconds(100)).has_value());
  EXPECT_EQ(sub->received().bytes, wanted);
  // The upstream links carried exactly the subscribed layers (relay XSUBs do not filter).
  EXPECT_EQ(hop1->stats().bytesDown, wanted);
  EXPECT_EQ(hop2->stats().bytesDown, wanted);
  EXPECT_EQ(hop1->stats().messagesDown, static_cast<std::uint64_t>(2 * kFrames));
  EXPECT_LT(wanted * 50, pub->sent(wire::topicForStream("s")).bytes);
  EXPECT_GE(hop2->stats().subscriptionsUp, 2u);
}

TEST(Relay, LateJoinerBehindARelayGetsTheLastInfo) {
  auto pub = take(Publisher::bind(testContext(), "inproc://ls-relay-late-up"));
  ASSERT_TRUE(pub);
  auto hop = take(Relay::start(testContext(), pub->endpoint(), "inproc://ls-relay-late-down"));
  ASSERT_TRUE(hop);
  auto first = take(Subscriber::connect(testContext(), hop->endpoint()));
  ASSERT_TRUE(first);
  ASSERT_TRUE(first->subscribe(wire::topicForInfo("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  ASSERT_TRUE(pub->publish(wire::topicForInfo("s"), makePayload(42, 200)));
  ASSERT_TRUE(first->receive(milliseconds(1000)).has_value());

  // A second node subscribes the same prefix: the relay is verbose, so the publisher sees it
  // and re-sends the info; the first node sees a duplicate (same sequence number).
  auto second = take(Subscriber::connect(testContext(), hop->endpoint()));
  ASSERT_TRUE(second);
  ASSERT_TRUE(second->subscribe(wire::topicForInfo("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 2; }));
  auto m = second->receive(milliseconds(1000));
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(payloadSeq(m->payload), 42u);
  auto dup = first->receive(milliseconds(1000));
  ASSERT_TRUE(dup.has_value());
  EXPECT_EQ(payloadSeq(dup->payload), 42u);
}

TEST(Relay, StopsPromptlyAndIdempotently) {
  auto pub = take(Publisher::bind(testContext(), "inproc://ls-relay-stop"));
  ASSERT_TRUE(pub);
  auto hop = take(Relay::start(testContext(), pub->endpoint(), "tcp://127.0.0.1:*"));
  ASSERT_TRUE(hop);
  const std::string down = hop->endpoint();
  const auto t0 = Clock::now();
  hop->stop();
  hop->stop();
  EXPECT_LT(Clock::now() - t0, milliseconds(500));
  // The downstream endpoint is free again (libzmq closes listeners asynchronously, so allow
  // it a moment, as a restarted server would).
  auto again = Relay::start(testContext(), pub->endpoint(), down);
  for (int i = 0; i < 50 && !again.ok(); ++i) {
    std::this_thread::sleep_for(milliseconds(20));
    again = Relay::start(testContext(), pub->endpoint(), down);
  }
  EXPECT_TRUE(again.ok()) << (again.ok() ? "" : again.error());
}

TEST(Relay, BadEndpointsAreErrors) {
  EXPECT_FALSE(Relay::start(testContext(), "nonsense://x", "inproc://ls-relay-bad").ok());
  EXPECT_FALSE(Relay::start(testContext(), "inproc://ls-relay-none", "nonsense://y").ok());
}

}  // namespace
}  // namespace ls::net
