// CURVE + ZAP: only allowlisted client keys receive anything; NULL, PLAIN, unlisted keys and
// clients that pin the wrong server key receive nothing. Key files round-trip.
#include "ls/net/curve.h"

#include <gtest/gtest.h>

#include <fstream>
#include <zmq.hpp>

#include "ls/net/internal/zmq_context.h"
#include "ls/net/publisher.h"
#include "ls/net/subscriber.h"
#include "ls/wire/topic.h"
#include "net/net_test_util.h"

namespace ls::net {
namespace {

using namespace ls::net::test;

KeyPair pair() {
  auto k = generateKeyPair();
  EXPECT_TRUE(k.ok()) << (k.ok() ? "" : k.error());
  return k.ok() ? k.value() : KeyPair{};
}

TEST(Curve, KeyPairsAreValidAndDistinct) {
  ASSERT_TRUE(curveAvailable());
  const KeyPair a = pair(), b = pair();
  EXPECT_EQ(a.publicKey.size(), 40u);
  EXPECT_EQ(a.secretKey.size(), 40u);
  EXPECT_TRUE(isValidKey(a.publicKey));
  EXPECT_TRUE(isValidKey(a.secretKey));
  EXPECT_NE(a.publicKey, b.publicKey);
  EXPECT_NE(a.secretKey, b.secretKey);
  auto derived = publicKeyOf(a.secretKey);
  ASSERT_TRUE(derived);
  EXPECT_EQ(derived.value(), a.publicKey);
  EXPECT_FALSE(isValidKey("short"));
  EXPECT_FALSE(isValidKey(std::string(40, '"')));  // '"' is not a Z85 character
  EXPECT_FALSE(publicKeyOf("bad").ok());
}

TEST(Curve, KeygenWritesSecretAndPublicFiles) {
  const auto dir = std::filesystem::temp_directory_path() / "ls_net_curve_test";
  std::filesystem::create_directories(dir);
  const auto base = dir / "server";
  auto keys = keygen(base);
  ASSERT_TRUE(keys);
  auto secret = readKeyFile(dir / "server.key");
  ASSERT_TRUE(secret);
  EXPECT_EQ(secret->publicKey, keys->publicKey);
  EXPECT_EQ(secret->secretKey, keys->secretKey);
  auto pub = readKeyFile(dir / "server.pub");
  ASSERT_TRUE(pub);
  EXPECT_EQ(pub->publicKey, keys->publicKey);
  EXPECT_TRUE(pub->secretKey.empty());
  const auto perms = std::filesystem::status(dir / "server.key").permissions();
  EXPECT_EQ(perms & (std::filesystem::perms::group_all | std::filesystem::perms::others_all),
            std::filesystem::perms::none);

  auto write = [&](const std::string& text) {
    std::ofstream(dir / "bad.key") << text;
    return readKeyFile(dir / "bad.key");
  };
  const KeyPair other = pair();
  EXPECT_FALSE(write("").ok());                                           // no public line
  EXPECT_FALSE(write("public abc\n").ok());                               // not a key
  EXPECT_FALSE(write("private " + keys->publicKey + "\n").ok());          // unknown field
  EXPECT_FALSE(write("public " + keys->publicKey + " x\n").ok());         // trailing text
  EXPECT_FALSE(write("public " + other.publicKey + "\nsecret " + keys->secretKey + "\n").ok());
  EXPECT_TRUE(write("# c\n\npublic " + keys->publicKey + "\r\n").ok());   // comments, CRLF
  EXPECT_FALSE(readKeyFile(dir / "missing.key").ok());
  EXPECT_FALSE(writeKeyFile(dir / "x.key", KeyPair{"bad", ""}).ok());
  std::filesystem::remove_all(dir);
}

// The one client-key loader (listen, the relay's upstream, lightstream-client): each refusal
// has its code and names the option and the file; a good pair loads as the files say.
TEST(Curve, ClientKeyLoaderRefusesWithACode) {
  const auto dir = std::filesystem::temp_directory_path() / "ls_net_client_curve_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  auto client = keygen(dir / "client");
  auto server = keygen(dir / "server");
  ASSERT_TRUE(client && server);
  const auto key = [&](const char* name) { return (dir / name).string(); };

  // Neither: no CURVE.
  auto none = loadClientCurve("", "");
  ASSERT_TRUE(none.ok()) << none.error();
  EXPECT_FALSE(none.value().has_value());
  // Both: this client's pair and the server's public key, from their files.
  auto both = loadClientCurve(key("client.key"), key("server.pub"));
  ASSERT_TRUE(both.ok()) << both.error();
  ASSERT_TRUE(both.value().has_value());
  EXPECT_EQ(both.value()->client.publicKey, client->publicKey);
  EXPECT_EQ(both.value()->client.secretKey, client->secretKey);
  EXPECT_EQ(both.value()->serverPublicKey, server->publicKey);

  struct Case {
    std::string clientKey, serverKey;
    ErrorCode code;
    std::string mentions;
  };
  std::ofstream(dir / "corrupt.key") << "public nonsense\n";
  const Case cases[] = {
      {key("client.key"), "", ErrorCode::kInvalidArgument, "--server-key"},
      {"", key("server.pub"), ErrorCode::kInvalidArgument, "--client-key"},
      // the client's .pub where its .key belongs: no secret to authenticate with
      {key("client.pub"), key("server.pub"), ErrorCode::kInvalidArgument, "client.pub"},
      {key("missing.key"), key("server.pub"), ErrorCode::kNotFound, "missing.key"},
      {key("client.key"), key("missing.pub"), ErrorCode::kNotFound, "missing.pub"},
      {key("corrupt.key"), key("server.pub"), ErrorCode::kCorrupt, "corrupt.key"},
      {key("client.key"), key("corrupt.key"), ErrorCode::kCorrupt, "--server-key"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.clientKey + " | " + c.serverKey);
    auto r = loadClientCurve(c.clientKey, c.serverKey);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.code(), c.code) << r.error();
    EXPECT_NE(r.error().find(c.mentions), std::string::npos) << r.error();
    EXPECT_EQ(r.error().find('\n'), std::string::npos) << r.error();
  }
  std::filesystem::remove_all(dir);
}

TEST(Curve, InvalidOptionsAreErrors) {
  PublisherOptions po;
  po.curve = CurveServerOptions{"not a key", {}};
  EXPECT_FALSE(Publisher::bind(testContext(), "tcp://127.0.0.1:*", po).ok());
  po.curve = CurveServerOptions{pair().secretKey, {"bad client key"}};
  EXPECT_FALSE(Publisher::bind(testContext(), "tcp://127.0.0.1:*", po).ok());
  SubscriberOptions so;
  so.curve = CurveClientOptions{pair(), "bad server key"};
  EXPECT_FALSE(Subscriber::connect(testContext(), "tcp://127.0.0.1:1", so).ok());
}

// Counts every message that arrives within `quiet` of the previous one.
std::uint64_t drain(Subscriber& sub, milliseconds quiet) {
  std::uint64_t n = 0;
  while (sub.receive(quiet)) ++n;
  return n;
}

TEST(Curve, OnlyAllowlistedKeysReceive) {
  ASSERT_TRUE(curveAvailable());
  const KeyPair server = pair(), listed = pair(), unlisted = pair();
  PublisherOptions po;
  po.sendHighWaterMark = 2000;  // none of the 1000 may be dropped
  po.curve = CurveServerOptions{server.secretKey, {listed.publicKey}};
  auto pub = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", po));
  ASSERT_TRUE(pub);
  const std::string endpoint = pub->endpoint();

  auto client = [&](std::optional<CurveClientOptions> curve) {
    SubscriberOptions so;
    so.receiveHighWaterMark = 2000;
    so.curve = std::move(curve);
    auto sub = take(Subscriber::connect(testContext(), endpoint, so));
    if (sub) {
      EXPECT_TRUE(sub->subscribe("").ok());
    }
    return sub;
  };
  auto good = client(CurveClientOptions{listed, server.publicKey});
  auto stranger = client(CurveClientOptions{unlisted, server.publicKey});
  auto wrongServer = client(CurveClientOptions{listed, unlisted.publicKey});  // pins another
  auto plainNull = client(std::nullopt);
  zmq::socket_t plain(internal::zmqContext(testContext()), zmq::socket_type::sub);
  plain.set(zmq::sockopt::linger, 0);
  plain.set(zmq::sockopt::plain_username, "user");
  plain.set(zmq::sockopt::plain_password, "pass");
  plain.set(zmq::sockopt::subscribe, "");
  plain.connect(endpoint);

  // The listed client is admitted and subscribes; the stranger has been refused by ZAP.
  ASSERT_TRUE(pumpUntil(*pub, [&] {
    return pub->stats().subscriptions >= 1 && pub->stats().authRefused >= 1;
  }));
  // Give every other client time to finish (or fail) its handshake and subscribe.
  const auto settle = Clock::now() + milliseconds(300);
  while (Clock::now() < settle) pub->pump(milliseconds(10));
  for (int i = 0; i < 1000; ++i)
    ASSERT_TRUE(pub->publish(wire::topicForLayer("s", 0), makePayload(static_cast<std::uint64_t>(i), 200)));

  std::uint64_t goodCount = 0;
  const auto deadline = Clock::now() + milliseconds(5000);
  while (goodCount < 1000 && Clock::now() < deadline)
    if (auto m = good->receive(milliseconds(100))) {
      EXPECT_EQ(payloadSeq(m->payload), goodCount);
      ++goodCount;
    }
  EXPECT_EQ(goodCount, 1000u);
  EXPECT_EQ(drain(*stranger, milliseconds(200)), 0u);
  EXPECT_EQ(drain(*wrongServer, milliseconds(50)), 0u);
  EXPECT_EQ(drain(*plainNull, milliseconds(50)), 0u);
  std::uint64_t plainCount = 0;
  zmq::message_t part;
  while (plain.recv(part, zmq::recv_flags::dontwait)) ++plainCount;
  EXPECT_EQ(plainCount, 0u);
  // Only the listed client's subscription ever reached the publisher.
  pub->pump(milliseconds(50));
  EXPECT_EQ(pub->stats().subscriptions, 1u);
  EXPECT_GE(pub->stats().authAdmitted, 1u);
  EXPECT_GE(pub->stats().authRefused, 1u);
}

TEST(Curve, TwoServersShareOneZapHandlerWithTheirOwnAllowlists) {
  const KeyPair s1 = pair(), s2 = pair(), c1 = pair(), c2 = pair();
  PublisherOptions o1, o2;
  o1.curve = CurveServerOptions{s1.secretKey, {c1.publicKey}};
  o2.curve = CurveServerOptions{s2.secretKey, {c2.publicKey}};
  auto p1 = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", o1));
  auto p2 = take(Publisher::bind(testContext(), "tcp://127.0.0.1:*", o2));
  ASSERT_TRUE(p1 && p2);
  SubscriberOptions so;
  so.curve = CurveClientOptions{c2, s1.publicKey};  // c2 is listed on server 2, not server 1
  auto cross = take(Subscriber::connect(testContext(), p1->endpoint(), so));
  so.curve = CurveClientOptions{c1, s1.publicKey};
  auto own = take(Subscriber::connect(testContext(), p1->endpoint(), so));
  ASSERT_TRUE(cross && own);
  ASSERT_TRUE(cross->subscribe("").ok());
  ASSERT_TRUE(own->subscribe("").ok());
  ASSERT_TRUE(pumpUntil(*p1, [&] {
    return p1->stats().subscriptions >= 1 && p1->stats().authRefused >= 1;
  }));
  ASSERT_TRUE(p1->publish(wire::topicForInfo("s"), makePayload(5, 50)));
  EXPECT_TRUE(own->receive(milliseconds(1000)).has_value());
  EXPECT_FALSE(cross->receive(milliseconds(200)).has_value());
  EXPECT_EQ(p2->stats().authRefused, 0u);
}

}  // namespace
}  // namespace ls::net
