// The take layer: one frame count for the recorder, inspect and export. A late joiner's
// last-value re-send that lands inside a frame (layer 0 of frame n, then the levels of frame
// n - 1: net/publisher.h) once read as "sequence went back from 483 to 482" with one frame more
// recorded than inspected and fewer exported; now all three agree and no segment is invented.
#include <vector>

#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/frame_processor.h"
#include "ls/record/mcap.h"
#include "ls/record/take.h"
#include "ls/wire/stream_writer.h"
#include "ls/wire/topic.h"
#include "record/record_test_util.h"
#include "wire/cell_levels.h"

namespace ls::record {
namespace {

constexpr std::size_t kN = 216;  // levels 8, 24, 72, 216
constexpr int kFrames = 20;
constexpr int kJoin = 8;  // the recorder joins at this frame

using Msg = wire::MemorySink::Message;

// A `serve --weights both` stream: layers and cell levels, one vector of messages per frame
// (from its layer 0 on; StreamInfo and Stats where the writer put them).
std::vector<std::vector<Msg>> bothStream() {
  wire::MemorySink sink;
  std::uint64_t clockNs = 1'000'000'000;
  wire::StreamWriterOptions o;
  o.info.streamId = "rec";
  o.info.fps = 30.0f;
  o.layers = true;
  o.levels = true;
  o.clock = [&clockNs] { return clockNs; };
  wire::StreamWriter w(sink, o);
  FrameProcessor proc(ls::test::cellLevelOptions(kN));
  for (int f = 0; f < kFrames; ++f) {
    EXPECT_TRUE(w.writeFrame(proc.process(testmaps::sunSky(0.1 * f, 0.6, 0.05, 3000.0),
                                          clockNs - 5'000'000)).ok());
    clockNs += 33'333'333;
  }
  std::vector<std::vector<Msg>> frames;
  for (const Msg& m : sink.messages) {
    const wire::TopicParts p = wire::parseTopic(m.topic);
    if (p.kind == wire::TopicKind::kLayer && p.layer == 0) frames.emplace_back();
    if (frames.empty()) frames.emplace_back();  // the StreamInfo before frame 0
    frames.back().push_back(m);
  }
  return frames;
}

// What a recorder that subscribed during layer 0 of frame kJoin receives: the StreamInfo, layer
// 0 of kJoin, then the publisher's re-send of the last values (layers 1.. and levels of frame
// kJoin - 1: they were the newest of their topics), then the rest of the stream.
std::vector<Msg> lateJoinerTake(const std::vector<std::vector<Msg>>& frames) {
  std::vector<Msg> take;
  for (const auto& f : frames) {
    for (const Msg& m : f) {
      if (wire::parseTopic(m.topic).kind == wire::TopicKind::kInfo) {
        take.push_back(m);
        break;
      }
    }
    if (!take.empty()) break;
  }
  const std::vector<Msg>& join = frames.at(kJoin + 1);  // frames[0] starts with StreamInfo
  const std::vector<Msg>& before = frames.at(kJoin);
  take.push_back(join.front());  // layer 0 of kJoin
  for (const Msg& m : before) {
    const wire::TopicParts p = wire::parseTopic(m.topic);
    if ((p.kind == wire::TopicKind::kLayer && p.layer != 0) || p.kind == wire::TopicKind::kLevel)
      take.push_back(m);
  }
  for (std::size_t i = 1; i < join.size(); ++i) take.push_back(join[i]);
  for (std::size_t f = kJoin + 2; f < frames.size(); ++f)
    for (const Msg& m : frames[f]) take.push_back(m);
  return take;
}

TEST(Take, LateJoinersResendIsNeitherAFrameNorARestart) {
  const auto frames = bothStream();
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kFrames + 1));
  const std::vector<Msg> msgs = lateJoinerTake(frames);
  const auto path = test::tempDir() / "late-joiner.mcap";
  McapWriterCounters recorded;
  {
    Result<std::unique_ptr<McapWriter>> w = McapWriter::open(path, {});
    ASSERT_TRUE(w.ok());
    std::uint64_t t = 1'000'000'000;
    for (const Msg& m : msgs) w.value()->write(m.topic, wire::bytesOf(m.payload), t += 1'000'000);
    recorded = w.value()->counters();
    ASSERT_TRUE(w.value()->close().ok());
  }
  // Frames kJoin .. kFrames - 1, one segment, nothing lost.
  EXPECT_EQ(recorded.frames, static_cast<std::uint64_t>(kFrames - kJoin));
  EXPECT_EQ(recorded.segments, 1u);
  EXPECT_EQ(recorded.framesLost, 0u);

  Result<TakeSummary> s = inspectTake(path);
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->frames, recorded.frames);
  EXPECT_EQ(s->segments.size(), 1u);
  for (const auto& seg : s->segments) EXPECT_EQ(seg.at("reason"), "first StreamInfo");
  EXPECT_GT(s->staleResends, 0u);
  EXPECT_EQ(s->framesMissing, 0u);
  // --quick takes the recorder's count.
  Result<TakeSummary> quick = inspectTake(path, {.quick = true});
  ASSERT_TRUE(quick.ok());
  EXPECT_EQ(quick->frames, recorded.frames);

  // Every frame of the take is whole at every level: export takes them all.
  for (int level : {-1, 0, 2}) {
    ExportOptions eo;
    eo.level = level;
    Result<TakeExport> e = exportTake(path, eo);
    ASSERT_TRUE(e.ok()) << e.error();
    EXPECT_EQ(e->takeFrames, recorded.frames) << level;
    EXPECT_EQ(e->frames.size(), recorded.frames) << level;
    EXPECT_EQ(e->incomplete, 0u) << level;
    EXPECT_EQ(e->frames.front().sequence, static_cast<std::uint64_t>(kJoin)) << level;
  }
}

// A take cut inside its last frame: export says how many frames it could not assemble.
TEST(Take, ExportCountsTheFramesItCouldNotAssemble) {
  const auto frames = bothStream();
  const auto path = test::tempDir() / "cut.mcap";
  {
    Result<std::unique_ptr<McapWriter>> w = McapWriter::open(path, {});
    ASSERT_TRUE(w.ok());
    std::uint64_t t = 1'000'000'000;
    for (std::size_t f = 0; f < frames.size(); ++f) {
      // The last frame stops after its layer 0 (a recorder stopped there).
      const std::size_t n = f + 1 == frames.size() ? 1 : frames[f].size();
      for (std::size_t i = 0; i < n; ++i)
        w.value()->write(frames[f][i].topic, wire::bytesOf(frames[f][i].payload), t += 1'000'000);
    }
    ASSERT_TRUE(w.value()->close().ok());
  }
  Result<TakeSummary> s = inspectTake(path);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->frames, static_cast<std::uint64_t>(kFrames));
  ExportOptions eo;
  eo.level = 1;
  Result<TakeExport> e = exportTake(path, eo);
  ASSERT_TRUE(e.ok()) << e.error();
  EXPECT_EQ(e->takeFrames, static_cast<std::uint64_t>(kFrames));
  EXPECT_EQ(e->frames.size(), static_cast<std::size_t>(kFrames - 1));
  EXPECT_EQ(e->incomplete, 1u);
}

// Empty results are errors with a code: a header only, a missing file, not MCAP.
TEST(Take, InspectOfNothingIsAnError) {
  const auto dir = test::tempDir();
  std::string head(reinterpret_cast<const char*>(kMcapMagic), 8);
  head.resize(30, '\0');  // a 30-byte file: magic and zeros
  test::writeFile(dir / "thirty.mcap", head);
  Result<TakeSummary> s = inspectTake(dir / "thirty.mcap");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), ErrorCode::kEmpty);
  EXPECT_NE(s.error().find("nothing to inspect"), std::string::npos) << s.error();
  EXPECT_EQ(s.error().find('\n'), std::string::npos);
  EXPECT_EQ(inspectTake(dir / "missing.mcap").code(), ErrorCode::kNotFound);
  test::writeFile(dir / "text.mcap", "hello, this is not an MCAP file at all");
  EXPECT_EQ(inspectTake(dir / "text.mcap").code(), ErrorCode::kCorrupt);
  // A closed take with no message at all (a recorder that got nothing).
  {
    Result<std::unique_ptr<McapWriter>> w = McapWriter::open(dir / "closed-empty.mcap", {});
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE(w.value()->close().ok());
  }
  EXPECT_EQ(inspectTake(dir / "closed-empty.mcap").code(), ErrorCode::kEmpty);
  EXPECT_EQ(exportTake(dir / "closed-empty.mcap", {}).code(), ErrorCode::kEmpty);
}

}  // namespace
}  // namespace ls::record
