// The Player (play's library object): a take out again in order, paced by the Pacer at its
// speed, StreamInfo first after a --start, and the empty results as errors.
#include <algorithm>
#include <atomic>
#include <chrono>

#include <gtest/gtest.h>

#include "ls/record/player.h"
#include "ls/wire/topic.h"
#include "record/record_test_util.h"

namespace ls::record {
namespace {

using Clock = std::chrono::steady_clock;

struct Recorded {
  std::vector<std::pair<std::string, std::string>> msgs;
  std::vector<std::uint64_t> logNs;
};

Recorded readBack(const std::filesystem::path& p) {
  Recorded r;
  Result<std::unique_ptr<McapReader>> reader = McapReader::open(p);
  EXPECT_TRUE(reader.ok());
  (void)reader.value()->read([&](const McapMessageView& m) {
    r.msgs.emplace_back(m.channel->topic,
                        std::string(reinterpret_cast<const char*>(m.data.data()), m.data.size()));
    r.logNs.push_back(m.logTimeNs);
    return true;
  });
  return r;
}

const std::filesystem::path& take() {
  static const std::filesystem::path p = [] {
    const auto path = test::tempDir() / "player.mcap";
    test::makeTake(path, {}, 30, 64);  // 30 frames at 30 Hz: 0.97 s of log time
    return path;
  }();
  return p;
}

TEST(Player, PlaysEveryMessageInOrderAtItsSpeed) {
  const Recorded source = readBack(take());
  for (double speed : {1.0, 2.0}) {
    PlayerOptions o;
    o.speed = speed;
    Result<std::unique_ptr<Player>> p = Player::open(take(), o);
    ASSERT_TRUE(p.ok()) << p.error();
    EXPECT_EQ(p.value()->stream(), "rec");
    wire::MemorySink out;
    std::atomic<bool> stop{false};
    const auto t0 = Clock::now();
    Result<PlayReport> r = p.value()->play(out, {}, stop);
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    ASSERT_TRUE(r.ok()) << r.error();
    ASSERT_EQ(out.messages.size(), source.msgs.size());
    for (std::size_t i = 0; i < source.msgs.size(); ++i) {
      ASSERT_EQ(out.messages[i].topic, source.msgs[i].first) << i;
      ASSERT_EQ(out.messages[i].payload, source.msgs[i].second) << i;
    }
    // The schedule: each message no earlier than its take time / speed (the Pacer waits), and
    // the whole play about as long (a loaded box adds lateness, never an early message).
    const double span = static_cast<double>(source.logNs.back() - source.logNs.front()) * 1e-9 / speed;
    EXPECT_GE(wall, span - 0.01) << speed;
    EXPECT_LT(wall, span + 1.0) << speed;
    for (std::size_t i = 0; i < source.msgs.size(); ++i) {
      const double due = static_cast<double>(source.logNs[i] - source.logNs.front()) / speed;
      const double sent = static_cast<double>(out.messages[i].logTimeNs - out.messages.front().logTimeNs);
      EXPECT_GE(sent, due - 2e6) << i;  // 2 ms: the first message's own lateness
    }
    EXPECT_TRUE(r->paced);
    EXPECT_GE(r->latenessP50Us, 0.0);
  }
}

TEST(Player, MaxIsUnpacedAndStartSendsTheStreamInfoFirst) {
  PlayerOptions o;
  o.speed = 0.0;  // max
  o.startS = 0.5;
  Result<std::unique_ptr<Player>> p = Player::open(take(), o);
  ASSERT_TRUE(p.ok());
  wire::MemorySink out;
  std::atomic<bool> stop{false};
  const auto t0 = Clock::now();
  Result<PlayReport> r = p.value()->play(out, {}, stop);
  ASSERT_TRUE(r.ok());
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 0.4);
  EXPECT_FALSE(r->paced);
  ASSERT_FALSE(out.messages.empty());
  EXPECT_EQ(wire::parseTopic(out.messages.front().topic).kind, wire::TopicKind::kInfo);
  EXPECT_LT(out.messages.size(), readBack(take()).msgs.size());
}

TEST(Player, EmptyResultsAreErrors) {
  PlayerOptions past;
  past.startS = 5.0;  // the take is under a second
  Result<std::unique_ptr<Player>> p = Player::open(take(), past);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.code(), ErrorCode::kEmpty);
  EXPECT_NE(p.error().find("past the end"), std::string::npos) << p.error();
  PlayerOptions bad;
  bad.startS = 0.5;
  bad.endS = 0.2;
  EXPECT_EQ(Player::open(take(), bad).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(parseSpeed("0").code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(parseSpeed("fast").code(), ErrorCode::kInvalidArgument);
  ASSERT_TRUE(parseSpeed("max").ok());
  EXPECT_EQ(parseSpeed("max").value(), 0.0);
  EXPECT_EQ(parseSpeed("0.5").value(), 0.5);
}

}  // namespace
}  // namespace ls::record
