// The one pacing scheduler (StreamServer's frame rate, the player's take times).
#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "ls/core/pacer.h"

namespace ls {
namespace {

using namespace std::chrono_literals;
using Clock = Pacer::Clock;

TEST(Pacer, MapsMediaTimeThroughTheSpeed) {
  PacerOptions o;
  o.speed = 2.0;
  Pacer p(o);
  const Clock::time_point t0 = Clock::now();
  p.start(t0);
  EXPECT_EQ(p.due(1s, t0), t0 + 500ms);
  EXPECT_EQ(p.due(0s, t0), t0);
  o.speed = 0.0;  // unpaced: everything is due now
  Pacer fast(o);
  fast.start(t0);
  EXPECT_EQ(fast.due(10s, t0 + 1ms), t0 + 1ms);
}

TEST(Pacer, FarBehindMovesTheScheduleInsteadOfABurst) {
  PacerOptions o;
  o.resyncAfter = 100ms;
  Pacer p(o);
  const Clock::time_point t0 = Clock::now();
  p.start(t0);
  // 50 ms late: kept (a small lag is caught up).
  EXPECT_EQ(p.due(1s, t0 + 1050ms), t0 + 1s);
  // 2 s late: the item is due now and the next one a period after it, not at once.
  EXPECT_EQ(p.due(2s, t0 + 4s), t0 + 4s);
  EXPECT_EQ(p.due(3s, t0 + 4s), t0 + 5s);
  // Without resyncAfter a late item keeps its time (the player's bursts of one frame).
  Pacer q;
  q.start(t0);
  EXPECT_EQ(q.due(2s, t0 + 4s), t0 + 2s);
}

TEST(Pacer, WaitServesIdleUntilDueAndStopsOnTheFlag) {
  PacerOptions o;
  o.maxStep = 5ms;
  o.fineWait = 2ms;
  Pacer p(o);
  std::atomic<bool> stop{false};
  int idles = 0;
  std::chrono::milliseconds longest{0};
  const auto t0 = Clock::now();
  p.start(t0);
  ASSERT_TRUE(p.wait(60ms, stop, [&](std::chrono::milliseconds ms) {
    ++idles;
    longest = std::max(longest, ms);
    std::this_thread::sleep_for(ms);
  }));
  EXPECT_GE(Clock::now() - t0, 60ms);
  EXPECT_GE(p.lateness(), 0ns);
  EXPECT_GE(idles, 5);  // 60 ms in steps of at most 5 ms
  EXPECT_LE(longest, 5ms);
  // A stop flag set while waiting ends the wait long before the due time.
  std::thread setter([&] {
    std::this_thread::sleep_for(20ms);
    stop = true;
  });
  const auto t1 = Clock::now();
  EXPECT_FALSE(p.wait(60s, stop));
  setter.join();
  EXPECT_LT(Clock::now() - t1, 5s);
}

}  // namespace
}  // namespace ls
