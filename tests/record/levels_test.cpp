// Recording light levels (schema 1.2): a take of a `serve --weights both` stream keeps every
// level topic byte for byte, counts each frame once (not once per level), and replays into a
// receiver of one level exactly as the live stream did; a take of one level alone counts its
// frames and gaps.
#include <set>

#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/frame_processor.h"
#include "ls/record/mcap.h"
#include "ls/wire/frame_receiver.h"
#include "ls/wire/topic.h"
#include "record/record_test_util.h"

#include "wire/cell_levels.h"

namespace ls::record {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kN = 216;  // levels 8, 24, 72, 216
constexpr int kFrames = 30;

// Writes kFrames frames of a sun moving across the sky, layers and cell levels, at 30 Hz of
// fake time, through `sink`; every message also into `sent`. `keep` filters topics (a
// recorder subscribed to some of them); `skip` is a frame the sink never sees.
void writeLevels(wire::MessageSink& sink, wire::MemorySink& sent,
                 const std::function<bool(std::string_view)>& keep = {}, int skip = -1) {
  struct Filter final : wire::MessageSink {
    wire::MessageSink* out = nullptr;
    wire::MemorySink* sent = nullptr;
    std::function<bool(std::string_view)> keep;
    bool drop = false;
    bool write(std::string_view topic, std::span<const std::uint8_t> payload,
               std::uint64_t logTimeNs) override {
      if (drop || (keep && !keep(topic))) return true;
      (void)sent->write(topic, payload, logTimeNs);
      return out->write(topic, payload, logTimeNs);
    }
  } filter;
  filter.out = &sink;
  filter.sent = &sent;
  filter.keep = keep;
  std::uint64_t clockNs = 1'000'000'000;
  wire::StreamWriterOptions o;
  o.info.streamId = "rec";
  o.info.fps = 30.0f;
  o.info.method = "havran";
  o.layers = true;
  o.levels = true;
  o.clock = [&clockNs] { return clockNs; };
  wire::StreamWriter w(filter, o);
  const FrameProcessorOptions po = ls::test::cellLevelOptions(kN);
  FrameProcessor proc(po);
  for (int f = 0; f < kFrames; ++f) {
    const PolarMap map = testmaps::sunSky(0.1 * f, 0.6, 0.05, 3000.0);
    filter.drop = f == skip;
    ASSERT_TRUE(w.writeFrame(proc.process(map, clockNs - 5'000'000)).ok());
    filter.drop = false;
    if (f % 10 == 9) {
      wire::StatsData st;
      st.fps = 30.0f;
      st.stages = {{"cells", 500.0, 700.0}};
      ASSERT_TRUE(w.writeStats(st));
    }
    clockNs += 33'333'333;
  }
}

// Every frame a receiver of `level` hands out, fed message by message.
std::vector<wire::ReceivedFrame> framesOf(const std::vector<wire::MemorySink::Message>& msgs,
                                          int level) {
  wire::FrameReceiverOptions o;
  o.stream = "rec";
  o.budget.weights = wire::StreamWeights::Cells;
  o.budget.level = level;
  wire::FrameReceiver r(o);
  std::vector<wire::ReceivedFrame> out;
  for (const wire::MemorySink::Message& m : msgs) {
    r.feed(m.topic, wire::bytesOf(m.payload), m.logTimeNs);
    if (std::optional<wire::ReceivedFrame> f = r.take()) out.push_back(std::move(*f));
  }
  EXPECT_EQ(r.stats().rejectedTotal(), 0u) << r.stats().describeRejections();
  return out;
}

TEST(RecordLevels, EveryLevelIsRecordedAndReplaysAsTheLiveStream) {
  const fs::path p = test::tempDir() / "levels.mcap";
  wire::MemorySink sent;
  {
    Result<std::unique_ptr<McapWriter>> w = McapWriter::open(p, McapWriterOptions{});
    ASSERT_TRUE(w.ok()) << w.error();
    writeLevels(*w.value(), sent);
    // Each frame once, whatever number of layers and levels carry it
    EXPECT_EQ(w.value()->counters().frames, static_cast<std::uint64_t>(kFrames));
    EXPECT_EQ(w.value()->counters().framesLost, 0u);
    EXPECT_EQ(w.value()->counters().segments, 1u);
    ASSERT_TRUE(w.value()->close().ok());
  }
  const test::ReadBack back = test::readAll(p);
  ASSERT_TRUE(back.result.issues.empty());
  ASSERT_EQ(back.messages.size(), sent.messages.size());
  std::set<int> levels;
  for (std::size_t i = 0; i < sent.messages.size(); ++i) {
    ASSERT_EQ(back.messages[i].topic, sent.messages[i].topic);
    ASSERT_EQ(back.messages[i].payload, sent.messages[i].payload);
    const wire::TopicParts parts = wire::parseTopic(back.messages[i].topic);
    if (parts.level) levels.insert(*parts.level);
  }
  EXPECT_EQ(levels, (std::set<int>{0, 1, 2, 3}));
  // The level channels carry the LightFrame schema; the segment metadata names the levels
  Result<std::unique_ptr<McapReader>> r = McapReader::open(p);
  ASSERT_TRUE(r.ok());
  for (const auto& [id, c] : r.value()->channels()) {
    if (wire::parseTopic(c.topic).kind != wire::TopicKind::kLevel) continue;
    EXPECT_EQ(r.value()->schemas().at(c.schemaId).name, "lightstream.v1.LightFrame") << c.topic;
  }
  bool segment = false;
  for (const McapMetadata& md : r.value()->metadata())
    if (md.name == "lightstream.segment") {
      segment = true;
      EXPECT_EQ(md.values.at("levels"), "4");
      EXPECT_EQ(md.values.at("layers"), "4");
    }
  EXPECT_TRUE(segment);
  // The replay gives every level's receiver exactly the live frames
  for (int level = 0; level < 4; ++level) {
    const std::vector<wire::ReceivedFrame> live = framesOf(sent.messages, level);
    const std::vector<wire::ReceivedFrame> replay = framesOf(back.messages, level);
    ASSERT_EQ(live.size(), static_cast<std::size_t>(kFrames));
    ASSERT_EQ(replay.size(), live.size());
    for (std::size_t f = 0; f < live.size(); ++f) {
      EXPECT_EQ(replay[f].meta.sequence, live[f].meta.sequence);
      EXPECT_EQ(replay[f].level, level);
      ASSERT_EQ(replay[f].lights.size(), wire::layerBoundaries(kN)[static_cast<std::size_t>(level)]);
      EXPECT_EQ(replay[f].lights.direction, live[f].lights.direction);
      EXPECT_EQ(replay[f].lights.rgb, live[f].lights.rgb);
      ASSERT_TRUE(replay[f].sh());
      EXPECT_EQ(*replay[f].sh(), *live[f].sh());
    }
    // The sun moves: the frames differ (the comparison is not of one repeated frame)
    EXPECT_NE(live.front().lights.direction, live.back().lights.direction);
  }
}

TEST(RecordLevels, ATakeOfOneLevelCountsItsFramesAndGaps) {
  const fs::path p = test::tempDir() / "one-level.mcap";
  wire::MemorySink sent;
  const std::string level1 = wire::topicForLevel("rec", 1);
  const auto keep = [&](std::string_view topic) {
    const wire::TopicParts parts = wire::parseTopic(topic);
    return topic == level1 || parts.kind == wire::TopicKind::kInfo ||
           parts.kind == wire::TopicKind::kHeartbeat || parts.kind == wire::TopicKind::kStats;
  };
  {
    Result<std::unique_ptr<McapWriter>> w = McapWriter::open(p, McapWriterOptions{});
    ASSERT_TRUE(w.ok()) << w.error();
    writeLevels(*w.value(), sent, keep, 12);  // frame 12 never reaches the recorder
    EXPECT_EQ(w.value()->counters().frames, static_cast<std::uint64_t>(kFrames - 1));
    EXPECT_EQ(w.value()->counters().framesLost, 1u);
    ASSERT_TRUE(w.value()->close().ok());
  }
  const test::ReadBack back = test::readAll(p);
  for (const wire::MemorySink::Message& m : back.messages) {
    const wire::TopicParts parts = wire::parseTopic(m.topic);
    EXPECT_TRUE(parts.kind != wire::TopicKind::kLayer && (!parts.level || *parts.level == 1))
        << m.topic;
  }
  const std::vector<wire::ReceivedFrame> frames = framesOf(back.messages, 1);
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kFrames - 1));
  for (const wire::ReceivedFrame& f : frames) EXPECT_EQ(f.lights.size(), 24u);
  // The tracker of `inspect` sees the same
  StreamTracker tracker;
  for (const wire::MemorySink::Message& m : back.messages)
    (void)tracker.feed(m.topic, wire::bytesOf(m.payload));
  EXPECT_EQ(tracker.frames(), static_cast<std::uint64_t>(kFrames - 1));
  EXPECT_EQ(tracker.framesLost(), 1u);
  EXPECT_EQ(tracker.gaps(), 1u);
}

}  // namespace
}  // namespace ls::record
