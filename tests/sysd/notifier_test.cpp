// ls::sysd::Notifier against a fake service manager: a datagram socket bound where
// NOTIFY_SOCKET points, read back message by message (the sd_notify(3) protocol).
#include "ls/sysd/notifier.h"

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "sysd/fake_manager.h"

namespace ls::sysd {
namespace {

using namespace std::chrono_literals;
using test::FakeManager;

#ifdef LS_HAVE_LIBSYSTEMD_TEST
constexpr bool kHaveLibsystemd = true;
#else
constexpr bool kHaveLibsystemd = false;
#endif

TEST(Notifier, WithoutNotifySocketEverythingIsANoOp) {
  ::unsetenv("NOTIFY_SOCKET");
  ::setenv("WATCHDOG_USEC", "1000000", 1);
  Notifier sd;
  EXPECT_FALSE(sd.enabled());
  EXPECT_FALSE(sd.unsupported());
  EXPECT_EQ(sd.watchdogTimeout().count(), 0);
  sd.notifyReady("x");
  sd.notifyStatus("y");
  sd.notifyWatchdog();
  sd.notifyStopping();
  EXPECT_TRUE(sd.ready());  // declared, so a loop does not ask again
  EXPECT_EQ(sd.counters().sent, 0u);
  EXPECT_EQ(sd.counters().failed, 0u);
  EXPECT_NE(sd.describe().find("no NOTIFY_SOCKET"), std::string::npos);
  ::unsetenv("WATCHDOG_USEC");
}

TEST(Notifier, ReadyStatusStoppingReachTheManager) {
  if (!kHaveLibsystemd) GTEST_SKIP() << "built without libsystemd";
  FakeManager m;
  ASSERT_TRUE(m.bound());
  Notifier sd;
  ASSERT_TRUE(sd.enabled());
  EXPECT_EQ(sd.watchdogTimeout().count(), 0);
  EXPECT_FALSE(sd.ready());
  sd.notifyReady("serving tcp://127.0.0.1:5555");
  EXPECT_EQ(m.next(), "READY=1\nSTATUS=serving tcp://127.0.0.1:5555");
  EXPECT_TRUE(sd.ready());
  // A second READY only updates the status; a status is one line.
  sd.notifyReady("again");
  EXPECT_EQ(m.next(), "STATUS=again");
  sd.notifyStatus("21.0 fps\n3 subscriptions");
  EXPECT_EQ(m.next(), "STATUS=21.0 fps 3 subscriptions");
  // No watchdog was asked for: keep-alives are not sent.
  sd.notifyWatchdog();
  EXPECT_EQ(m.next(), std::nullopt);
  sd.notifyStopping();
  EXPECT_EQ(m.next(), "STOPPING=1");
  sd.notifyStopping("source ended");
  EXPECT_EQ(m.next(), "STOPPING=1\nSTATUS=source ended");
  EXPECT_EQ(sd.counters().sent, 5u);
  EXPECT_EQ(sd.counters().failed, 0u);
}

TEST(Notifier, WatchdogIsSentAtMostEveryHalfTimeout) {
  if (!kHaveLibsystemd) GTEST_SKIP() << "built without libsystemd";
  FakeManager m;
  ASSERT_TRUE(m.bound());
  ::setenv("WATCHDOG_USEC", "2000000", 1);  // 2 s: a keep-alive at most every 1 s
  ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
  Notifier sd;
  ASSERT_EQ(sd.watchdogTimeout(), 2s);
  EXPECT_NE(sd.describe().find("watchdog 2 s"), std::string::npos) << sd.describe();
  const Notifier::Clock::time_point t0{};
  // A loop calling it every 10 ms for 10 s of (stepped) time: the first call sends, then one
  // every second: 10 keep-alives in all, never two closer than half the timeout.
  for (int i = 0; i < 1000; ++i) sd.notifyWatchdog(t0 + std::chrono::milliseconds(10 * i));
  EXPECT_EQ(m.pending(), 10);
  EXPECT_EQ(sd.counters().watchdogs, 10u);
  sd.notifyWatchdog(t0 + 10s);
  EXPECT_EQ(m.next(), "WATCHDOG=1");
}

TEST(Notifier, WatchdogOfAnotherProcessIsNotOurs) {
  if (!kHaveLibsystemd) GTEST_SKIP() << "built without libsystemd";
  FakeManager m;
  ASSERT_TRUE(m.bound());
  ::setenv("WATCHDOG_USEC", "2000000", 1);
  ::setenv("WATCHDOG_PID", std::to_string(::getpid() + 1).c_str(), 1);  // a parent's watchdog
  Notifier sd;
  EXPECT_EQ(sd.watchdogTimeout().count(), 0);
  sd.notifyWatchdog();
  EXPECT_EQ(m.next(), std::nullopt);
  // Malformed settings are no watchdog either, never an exception.
  ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
  ::setenv("WATCHDOG_USEC", "ten", 1);
  Notifier bad;
  EXPECT_EQ(bad.watchdogTimeout().count(), 0);
}

TEST(Notifier, AVanishedManagerIsCountedNotFatal) {
  if (!kHaveLibsystemd) GTEST_SKIP() << "built without libsystemd";
  FakeManager m;
  ASSERT_TRUE(m.bound());
  Notifier sd;
  m.removeSocket();
  sd.notifyReady("x");
  sd.notifyStatus("y");
  EXPECT_EQ(sd.counters().sent, 0u);
  EXPECT_EQ(sd.counters().failed, 2u);
  EXPECT_NE(sd.firstError().find("sd_notify"), std::string::npos) << sd.firstError();
  EXPECT_TRUE(sd.ready());
}

}  // namespace
}  // namespace ls::sysd
