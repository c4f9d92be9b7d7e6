// The one endpoint rule of every bind and connect (ls/net/endpoint.h).
#include "ls/net/endpoint.h"

#include <gtest/gtest.h>

namespace ls::net {
namespace {

std::string ok(const std::string& e, EndpointUse use) {
  Result<std::string> r = normaliseEndpoint(e, use);
  EXPECT_TRUE(r.ok()) << e << ": " << (r.ok() ? "" : r.error());
  return r.ok() ? r.value() : std::string();
}

void refused(const std::string& e, EndpointUse use, const std::string& why) {
  Result<std::string> r = normaliseEndpoint(e, use);
  ASSERT_FALSE(r.ok()) << e << " was accepted";
  EXPECT_EQ(r.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().find(why), std::string::npos) << r.error();
  EXPECT_NE(r.error().find(e), std::string::npos) << "the line names the endpoint: " << r.error();
}

TEST(Endpoint, LocalhostBecomesTheLoopbackAddress) {
  EXPECT_EQ(ok("tcp://localhost:5555", EndpointUse::kBind), "tcp://127.0.0.1:5555");
  EXPECT_EQ(ok("tcp://localhost:5555", EndpointUse::kConnect), "tcp://127.0.0.1:5555");
}

TEST(Endpoint, ValidFormsPassUnchanged) {
  for (const char* e : {"tcp://127.0.0.1:1", "tcp://127.0.0.1:65535", "tcp://*:5555",
                        "tcp://[::1]:5555", "tcp://eth0:5555", "ipc:///tmp/ls.sock",
                        "inproc://x", "tcp://127.0.0.1:*", "tcp://127.0.0.1:0"})
    EXPECT_EQ(ok(e, EndpointUse::kBind), e);
  for (const char* e : {"tcp://camera-host.studio:5555", "tcp://10.0.0.2:5556", "tcp://[::1]:7"})
    EXPECT_EQ(ok(e, EndpointUse::kConnect), e);
}

TEST(Endpoint, MalformedOnesAreRefusedWithTheReason) {
  refused("tcp://127.0.0.1:99999", EndpointUse::kBind, "65535");
  refused("tcp://127.0.0.1:-1", EndpointUse::kBind, "65535");
  refused("tcp://127.0.0.1:0", EndpointUse::kConnect, "1..65535");
  refused("tcp://127.0.0.1:*", EndpointUse::kConnect, "port number");
  refused("tcp://*:5555", EndpointUse::kConnect, "host");
  refused("tcp://nonsense", EndpointUse::kBind, "no port");
  refused("tcp://:5555", EndpointUse::kBind, "no host");
  refused("tcp://[::1:5555", EndpointUse::kConnect, "'['");
  refused("tcp://a b:5555", EndpointUse::kConnect, "not a host");
  refused("udp://127.0.0.1:5555", EndpointUse::kConnect, "unknown scheme 'udp'");
  refused("127.0.0.1:5555", EndpointUse::kConnect, "no scheme");
  refused("ipc://", EndpointUse::kBind, "empty");
  refused("", EndpointUse::kConnect, "no scheme");
}

TEST(Endpoint, LocalMeansOnlyThisHostCanReachIt) {
  for (const char* e : {"tcp://127.0.0.1:5555", "tcp://127.1.2.3:1", "tcp://localhost:5",
                        "tcp://[::1]:5", "ipc:///tmp/x", "inproc://y"})
    EXPECT_TRUE(isLocalEndpoint(e)) << e;
  for (const char* e : {"tcp://*:5555", "tcp://0.0.0.0:5555", "tcp://10.0.0.1:5", "tcp://[::]:5"})
    EXPECT_FALSE(isLocalEndpoint(e)) << e;
}

}  // namespace
}  // namespace ls::net
