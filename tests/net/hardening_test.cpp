// Stream hardening (issue 9): what a hostile or broken peer can do to a publisher or relay,
// each case bounded. The hostile peer speaks raw ZMTP 3.0 over a loopback TCP socket (as an
// attacker would), so nothing of it lives in this process's libzmq; the RSS of this process
// (publisher and relay run here) is the server's.
#include <arpa/inet.h>
#include <malloc.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "ls/net/curve.h"
#include "ls/net/internal/zmq_context.h"
#include "ls/net/publisher.h"
#include "ls/net/relay.h"
#include "ls/net/subscriber.h"
#include "ls/wire/topic.h"
#include "net/net_test_util.h"

namespace ls::net {
namespace {

using namespace ls::net::test;

// Resident set size of this process, bytes.
std::uint64_t rssBytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.starts_with("VmRSS:")) return std::stoull(line.substr(6)) * 1024;
  return 0;
}

PublisherOptions streamOptions() {
  PublisherOptions o;
  o.stream = "s";
  return o;
}

// Peak RSS since the last resetPeakRss() (VmHWM), bytes.
std::uint64_t peakRssBytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.starts_with("VmHWM:")) return std::stoull(line.substr(6)) * 1024;
  return 0;
}
void resetPeakRss() { std::ofstream("/proc/self/clear_refs") << "5"; }

int portOf(const std::string& endpoint) {
  return std::stoi(endpoint.substr(endpoint.rfind(':') + 1));
}

// A raw ZMTP 3.0 peer (NULL mechanism, socket type XSUB) on a loopback TCP connection: it
// sends what it is told, frame by frame, without any of libzmq's own limits.
class RawPeer {
 public:
  explicit RawPeer(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd_);
      fd_ = -1;
      return;
    }
    std::string greeting(64, '\0');
    greeting[0] = '\xFF';
    greeting[9] = '\x7F';
    greeting[10] = 3;  // ZMTP 3.0: subscriptions are messages
    greeting[11] = 0;
    std::memcpy(&greeting[12], "NULL", 4);
    std::string ready = std::string("\x05READY") + '\x0B' + "Socket-Type" +
                        std::string("\0\0\0\x04", 4) + "XSUB";
    std::string out = greeting + '\x04' + static_cast<char>(ready.size()) + ready;
    ok_ = write(out);
  }
  ~RawPeer() { close(); }
  bool connected() const { return fd_ >= 0 && ok_; }

  // A long frame: its header, then `size` bytes in 64 KiB pieces from one small buffer (so the
  // attacker's bytes are not this process's memory); stops when the peer is cut off.
  bool sendLongFrame(char first, std::uint64_t size) {
    std::string head(1, '\x02');
    for (int b = 7; b >= 0; --b) head += static_cast<char>((size >> (8 * b)) & 0xFF);
    if (!write(head + first)) return false;
    static const std::string chunk(64 << 10, 'a');
    for (std::uint64_t left = size - 1; left > 0;) {
      const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, chunk.size()));
      if (!write(chunk.substr(0, n))) return false;
      left -= n;
    }
    return true;
  }
  // Sends many frames in one write (a flood).
  bool sendFrames(const std::vector<std::string>& bodies) {
    std::string out;
    for (const std::string& b : bodies) {
      out += '\0';
      out += static_cast<char>(b.size());
      out += b;
    }
    return write(out);
  }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  bool write(const std::string& data) {
    std::size_t done = 0;
    while (done < data.size()) {
      const ssize_t n = ::send(fd_, data.data() + done, data.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return false;
      done += static_cast<std::size_t>(n);
    }
    return true;
  }
  int fd_ = -1;
  bool ok_ = false;
};

// Publishes `frames` frames of stream "s" (info + two layers) and counts what `sub` receives.
std::uint64_t deliver(Publisher& pub, Subscriber& sub, int frames, std::uint64_t seq0) {
  std::uint64_t got = 0;
  for (int f = 0; f < frames; ++f) {
    (void)pub.publish(wire::topicForLayer("s", 0), makePayload(seq0 + static_cast<std::uint64_t>(f), 300));
    pub.pump(milliseconds(2));
    while (auto m = sub.receive(milliseconds(0))) ++got;
  }
  const auto deadline = Clock::now() + milliseconds(2000);
  while (got < static_cast<std::uint64_t>(frames) && Clock::now() < deadline) {
    if (sub.receive(milliseconds(20))) ++got;
    pub.pump(milliseconds(0));
  }
  return got;
}

// Issue 9, row 1: one 1 MiB subscription to the relay, then the peer disconnects: the relay
// SIGSEGV'd (a recursion in libzmq's subscription trie). Now the frame is refused by
// ZMQ_MAXMSGSIZE before it is buffered; 10 MiB too; the relay keeps forwarding.
TEST(Hardening, RelaySurvivesOneAndTenMiBSubscriptions) {
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", streamOptions()));
  ASSERT_TRUE(pub);
  auto relay = take(Relay::start(testContext(), pub->endpoint(), "tcp://127.0.0.1:*"));
  ASSERT_TRUE(relay);
  const std::uint64_t rss0 = rssBytes();
  for (std::size_t mib : {1u, 10u, 10u, 10u, 10u}) {
    RawPeer attacker(portOf(relay->endpoint()));
    ASSERT_TRUE(attacker.connected());
    (void)attacker.sendLongFrame('\x01', static_cast<std::uint64_t>(mib) << 20);
    std::this_thread::sleep_for(milliseconds(50));
    attacker.close();
  }
  std::this_thread::sleep_for(milliseconds(100));
  const std::uint64_t grown = rssBytes() - std::min(rssBytes(), rss0);

  auto sub = take(Subscriber::connect(testContext(), relay->endpoint()));
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForStream("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  EXPECT_EQ(deliver(*pub, *sub, 50, 0), 50u) << "the relay no longer forwards";
  EXPECT_LT(grown, 20u << 20) << "RSS grew by " << grown << " bytes";
  std::printf("relay after 1 + 4 x 10 MiB subscriptions: RSS +%.1f MB, still forwarding\n",
              static_cast<double>(grown) / 1e6);
}

// Rows 2-3: 10 MiB subscriptions to the server: RSS +1 GB and multi-second gaps before; now the
// peer is dropped at the frame header and the subscriber keeps every frame.
TEST(Hardening, TenMiBSubscriptionsCostThePublisherNothing) {
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", streamOptions()));
  ASSERT_TRUE(pub);
  auto sub = take(Subscriber::connect(testContext(), pub->endpoint()));
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForLayer("s", 0)).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  const std::uint64_t rss0 = rssBytes();
  std::vector<std::unique_ptr<RawPeer>> attackers;
  for (int k = 0; k < 4; ++k) {
    attackers.push_back(std::make_unique<RawPeer>(portOf(pub->endpoint())));
    ASSERT_TRUE(attackers.back()->connected());
  }
  std::thread flood([&] {
    for (auto& a : attackers) (void)a->sendLongFrame('\x01', 10u << 20);
  });
  EXPECT_EQ(deliver(*pub, *sub, 100, 0), 100u);
  flood.join();
  const std::uint64_t grown = rssBytes() - std::min(rssBytes(), rss0);
  EXPECT_LT(grown, 20u << 20) << "RSS grew by " << grown << " bytes";
  std::printf("publisher after 4 x 10 MiB subscriptions: RSS +%.1f MB\n",
              static_cast<double>(grown) / 1e6);
}

// Row 7: 100 000 distinct subscriptions (fps 21 -> 14.7 before). Junk that can match no topic is
// refused; the set the publisher holds stays bounded; every frame arrives.
TEST(Hardening, DistinctJunkSubscriptionsAreRefusedAndBounded) {
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", streamOptions()));
  ASSERT_TRUE(pub);
  auto sub = take(Subscriber::connect(testContext(), pub->endpoint()));
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForLayer("s", 0)).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  RawPeer attacker(portOf(pub->endpoint()));
  ASSERT_TRUE(attacker.connected());
  constexpr int kJunk = 100000;
  std::vector<std::string> batch;
  for (int i = 0; i < kJunk; ++i) {
    // Half garbage, half plausible-looking prefixes of other streams (capped).
    batch.push_back(i % 2 ? "\x01zz" + std::to_string(i) : "\x01ls1/x" + std::to_string(i) + "/");
  }
  const std::uint64_t rss0 = rssBytes();  // the attacker's batch is already allocated
  resetPeakRss();
  std::thread flood([&] { (void)attacker.sendFrames(batch); });
  const std::uint64_t got = deliver(*pub, *sub, 100, 0);
  flood.join();
  ASSERT_TRUE(pumpUntil(*pub, [&] {
    return pub->stats().subscriptionsRefused + pub->stats().subscriptions >= kJunk + 1;
  }, milliseconds(10000)));
  EXPECT_EQ(got, 100u);
  const PublisherStats s = pub->stats();
  // The garbage half and everything beyond maxOtherSubscriptions of the rest.
  EXPECT_GE(s.subscriptionsRefused, static_cast<std::uint64_t>(kJunk - 1024));
  // Held: what stays after the flood, once freed memory is returned (malloc_trim); peak:
  // libzmq queues a burst of subscriptions between its I/O thread and ours while we refuse
  // them (transient, a few hundred bytes each).
  const std::uint64_t peak = peakRssBytes() - std::min(peakRssBytes(), rss0);
  malloc_trim(0);
  const std::uint64_t connected = rssBytes() - std::min(rssBytes(), rss0);
  attacker.close();
  batch = {};
  // libzmq frees the peer's state when its pipe terminates (asynchronously: wait up to 3 s).
  std::uint64_t grown = 0;
  for (const auto until = Clock::now() + milliseconds(3000); Clock::now() < until;) {
    pub->pump(milliseconds(50));
    malloc_trim(0);
    grown = rssBytes() - std::min(rssBytes(), rss0);
    if (grown < (20u << 20)) break;
  }
  std::printf("while the attacker stays connected: RSS +%.1f MB\n",
              static_cast<double>(connected) / 1e6);
  EXPECT_LT(grown, 20u << 20) << "RSS grew by " << grown << " bytes";
  std::printf("100000 junk subscriptions: %llu refused, RSS held +%.1f MB (peak +%.1f MB)\n",
              static_cast<unsigned long long>(s.subscriptionsRefused),
              static_cast<double>(grown) / 1e6, static_cast<double>(peak) / 1e6);
}

// Rows 5-6: a subscription flood (publishing stopped: 5 heartbeats instead of ~105) and 20 000
// repeated subscriptions to a layer prefix (each re-sent every cached layer to every
// subscriber). Now a publish() spends at most its subscription budget, and the cache re-send of
// a topic happens at most once per cacheResendInterval whatever the flood's rate.
TEST(Hardening, SubscriptionFloodNeitherDelaysFramesNorMultipliesCacheCopies) {
  PublisherOptions po = streamOptions();
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", po));
  ASSERT_TRUE(pub);
  ASSERT_TRUE(pub->publish(wire::topicForInfo("s"), makePayload(1, 200)));
  auto sub = take(Subscriber::connect(testContext(), pub->endpoint()));
  ASSERT_TRUE(sub);
  ASSERT_TRUE(sub->subscribe(wire::topicForStream("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().cacheResends >= 1; }));
  while (sub->receive(milliseconds(50))) {
  }
  const std::uint64_t resends0 = pub->stats().cacheResends;
  const std::uint64_t subs0 = pub->stats().subscriptions;

  // The flood comes from a libzmq XSUB peer (one repeated prefix: its own state stays small).
  zmq::socket_t attacker(internal::zmqContext(testContext()), zmq::socket_type::xsub);
  attacker.set(zmq::sockopt::linger, 0);
  attacker.connect(pub->endpoint());
  const std::string flooded = "\x01" + wire::topicForInfo("s");
  attacker.send(zmq::buffer(flooded));
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions > subs0; }))
      << "the attacker's first subscription did not arrive";
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> sent{0};
  std::thread flood([&] {
    while (!stop) {
      if (attacker.send(zmq::buffer(flooded), zmq::send_flags::dontwait)) {
        ++sent;
      } else {
        std::this_thread::yield();
      }
    }
  });
  // 2 s at 20 fps: a frame (layer 0 + heartbeat) every 50 ms, served while idle.
  constexpr auto kPeriod = milliseconds(50);
  const auto t0 = Clock::now();
  auto next = t0;
  double worstCallMs = 0.0;
  std::uint64_t frames = 0;
  std::uint64_t received = 0;
  double worstGapMs = 0.0;
  auto lastArrival = Clock::now();
  while (Clock::now() - t0 < milliseconds(2000)) {
    const auto c0 = Clock::now();
    (void)pub->publish(wire::topicForLayer("s", 0), makePayload(100 + frames, 300));
    (void)pub->heartbeat();
    worstCallMs = std::max(
        worstCallMs, std::chrono::duration<double, std::milli>(Clock::now() - c0).count());
    ++frames;
    next += kPeriod;
    while (Clock::now() < next) {
      pub->pump(std::chrono::duration_cast<milliseconds>(next - Clock::now()));
      while (auto m = sub->receive(milliseconds(0))) {
        if (m->topic != wire::topicForLayer("s", 0)) continue;
        ++received;
        const auto now = Clock::now();
        worstGapMs = std::max(worstGapMs,
                              std::chrono::duration<double, std::milli>(now - lastArrival).count());
        lastArrival = now;
      }
    }
  }
  const double elapsedS = std::chrono::duration<double>(Clock::now() - t0).count();
  stop = true;
  flood.join();
  attacker.close();
  const std::uint64_t resends = pub->stats().cacheResends - resends0;
  const std::uint64_t handled = pub->stats().subscriptions - subs0;
  std::printf("flood of %llu subscriptions in %.1f s: %llu frames published, %llu received, "
              "worst publish call %.2f ms, worst gap at the subscriber %.1f ms, %llu cache "
              "re-sends (%llu deferred), %llu subscriptions handled\n",
              static_cast<unsigned long long>(sent.load()), elapsedS,
              static_cast<unsigned long long>(frames), static_cast<unsigned long long>(received),
              worstCallMs, worstGapMs, static_cast<unsigned long long>(resends),
              static_cast<unsigned long long>(pub->stats().cacheResendsDeferred),
              static_cast<unsigned long long>(handled));
  ASSERT_GT(handled, 20000u) << "the flood did not reach the publisher";
  // Frames kept their pace: ~40 in 2 s (generous bounds for a loaded machine).
  EXPECT_GE(frames, 30u);
  EXPECT_GE(received, frames * 9 / 10);
  // A publish() call serves subscriptions for at most 1 ms of its own; libzmq's moving of the
  // flood between threads and a loaded 2-core machine add to that, so ctest asserts only a
  // generous bound (20x below the 5.5 s gaps before); the figures are printed above.
  EXPECT_LT(worstCallMs, 250.0);
  // At most one re-send of the info per 200 ms interval (plus the one at its start).
  EXPECT_LE(static_cast<double>(resends), elapsedS / 0.2 + 2.0);
}

// Rows 6 and 9: 20 000 repeated subscriptions to a layer prefix re-sent every cached layer to
// every subscriber (11.6 MB extra at one listen), and 50 subscribers joining at once cost the
// others 5-8 frames. Stable libzmq cannot send to one peer (ZMQ_XPUB_MANUAL_LAST_VALUE is a
// draft), so the trade is: every subscriber may get one extra copy of each cached topic per
// 200 ms interval, and a late joiner waits at most that long for it.
TEST(Hardening, RepeatedAndMassSubscriptionsCostBoundedCopies) {
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", streamOptions()));
  ASSERT_TRUE(pub);
  constexpr int kLayers = 4;
  for (int k = 0; k < kLayers; ++k)
    ASSERT_TRUE(pub->publish(wire::topicForLayer("s", k), makePayload(1, 6000)));
  auto passive = take(Subscriber::connect(testContext(), pub->endpoint()));
  ASSERT_TRUE(passive);
  ASSERT_TRUE(passive->subscribe(wire::topicForStream("s")).ok());
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }));
  while (passive->receive(milliseconds(100))) pub->pump(milliseconds(0));
  const std::uint64_t bytes0 = passive->received().bytes;

  zmq::socket_t attacker(internal::zmqContext(testContext()), zmq::socket_type::xsub);
  attacker.set(zmq::sockopt::linger, 0);
  attacker.set(zmq::sockopt::sndhwm, 30000);
  attacker.connect(pub->endpoint());
  const std::string prefix = "\x01ls1/s/layer/";
  const std::uint64_t subs0 = pub->stats().subscriptions;
  for (int i = 0; i < 20000; ++i) attacker.send(zmq::buffer(prefix));
  // 50 nodes join at once.
  std::vector<std::unique_ptr<Subscriber>> joiners;
  for (int i = 0; i < 50; ++i) {
    joiners.push_back(take(Subscriber::connect(testContext(), pub->endpoint())));
    ASSERT_TRUE(joiners.back());
    ASSERT_TRUE(joiners.back()->subscribe(wire::topicForStream("s")).ok());
  }
  const auto t0 = Clock::now();
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= subs0 + 20050; },
                        milliseconds(10000)));
  // Every joiner gets the cached layers (the deferred re-send comes within 200 ms).
  const auto deadline = Clock::now() + milliseconds(3000);
  std::size_t served = 0;
  while (served < joiners.size() && Clock::now() < deadline) {
    pub->pump(milliseconds(5));
    served = 0;
    for (auto& j : joiners) {
      while (j->receive(milliseconds(0))) {
      }
      if (j->received().messages >= kLayers) ++served;
    }
  }
  const double elapsedS = std::chrono::duration<double>(Clock::now() - t0).count();
  while (passive->receive(milliseconds(50))) pub->pump(milliseconds(0));
  const std::uint64_t extra = passive->received().bytes - bytes0;
  const std::uint64_t oneCopy = kLayers * (wire::topicForLayer("s", 0).size() + 6000);
  std::printf("20000 repeated + 50 joining subscriptions in %.2f s: %llu extra bytes at an "
              "existing subscriber (%.1f copies of the cache; before: 20050), %llu re-sends, "
              "%zu of 50 joiners served\n",
              elapsedS, static_cast<unsigned long long>(extra),
              static_cast<double>(extra) / static_cast<double>(oneCopy),
              static_cast<unsigned long long>(pub->stats().cacheResends), served);
  EXPECT_EQ(served, joiners.size());
  // At most one copy per 200 ms interval (plus the first), far below one copy per subscription.
  EXPECT_LE(static_cast<double>(extra),
            static_cast<double>(oneCopy) * (elapsedS / 0.2 + 2.0));
  EXPECT_LT(extra, 100 * oneCopy);
}

// Row 16: a relay in front of a CURVE server delivered nothing. Now: server -> relay 1 ->
// relay 2 -> node, CURVE on every link, each hop admitting only its listed key; a node whose
// key is not listed at relay 2 gets nothing and is counted.
TEST(Hardening, RelayCurveAdmitsAListedKeyThroughTwoHopsAndNothingElse) {
  ASSERT_TRUE(curveAvailable());
  auto keys = [] {
    Result<KeyPair> k = generateKeyPair();
    EXPECT_TRUE(k.ok());
    return k.value();
  };
  const KeyPair server = keys(), hop1 = keys(), hop2 = keys(), node = keys(), stranger = keys();
  PublisherOptions po = streamOptions();
  po.curve = CurveServerOptions{server.secretKey, {hop1.publicKey}};
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", po));
  ASSERT_TRUE(pub);
  RelayOptions r1;
  r1.upstreamCurve = CurveClientOptions{hop1, server.publicKey};
  r1.downstreamCurve = CurveServerOptions{hop1.secretKey, {hop2.publicKey}};
  auto relay1 = take(Relay::start(testContext(), pub->endpoint(), "tcp://127.0.0.1:*", r1));
  ASSERT_TRUE(relay1);
  RelayOptions r2;
  r2.upstreamCurve = CurveClientOptions{hop2, hop1.publicKey};
  r2.downstreamCurve = CurveServerOptions{hop2.secretKey, {node.publicKey}};
  auto relay2 = take(Relay::start(testContext(), relay1->endpoint(), "tcp://127.0.0.1:*", r2));
  ASSERT_TRUE(relay2);
  auto client = [&](const KeyPair& k) {
    SubscriberOptions so;
    so.curve = CurveClientOptions{k, hop2.publicKey};
    auto s = take(Subscriber::connect(testContext(), relay2->endpoint(), so));
    if (s) {
      EXPECT_TRUE(s->subscribe(wire::topicForStream("s")).ok());
    }
    return s;
  };
  auto good = client(node);
  auto bad = client(stranger);
  ASSERT_TRUE(good && bad);
  ASSERT_TRUE(pumpUntil(*pub, [&] { return pub->stats().subscriptions >= 1; }, milliseconds(5000)));
  EXPECT_EQ(deliver(*pub, *good, 50, 0), 50u);
  std::uint64_t leaked = 0;
  while (bad->receive(milliseconds(100))) ++leaked;
  EXPECT_EQ(leaked, 0u);
  EXPECT_GE(relay2->stats().authRefused, 1u);
  EXPECT_GE(relay2->stats().authAdmitted, 1u);
  EXPECT_GE(relay1->stats().authAdmitted, 1u);
  EXPECT_EQ(relay1->stats().authRefused, 0u);
}

}  // namespace
}  // namespace ls::net
