// The core's no-allocation-per-frame guarantee (tests/core/frame_processor_test.cpp) extends
// through the wire: once the StreamWriter has written a stream's first frame, writing frames
// (layers and / or levels, StreamInfo at its cadence, heartbeats) allocates nothing. The sink
// here keeps the last message of each topic in storage it reserved when the topic first came,
// so it allocates nothing either (MemorySink copies every message: it is not such a sink).
#include "core/count_allocations.h"

#include <algorithm>
#include <cstring>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/warp_test_maps.h"
#include "ls/core/frame_processor.h"
#include "ls/wire/frame.h"
#include "ls/wire/stream_writer.h"

namespace ls::wire {
namespace {

class LastMessageSink final : public MessageSink {
 public:
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t) override {
    ++messages;
    for (Slot& s : slots)
      if (s.topic == topic) {
        s.payload.assign(payload.begin(), payload.end());
        return true;
      }
    Slot& s = slots.emplace_back();
    s.topic = topic;
    s.payload.reserve(1 << 16);
    s.payload.assign(payload.begin(), payload.end());
    return true;
  }
  struct Slot {
    std::string topic;
    std::vector<std::uint8_t> payload;
  };
  std::vector<Slot> slots;
  std::size_t messages = 0;
};

constexpr std::uint64_t kPeriod = 33'333'333;

std::vector<PolarMap> someMaps() {
  std::vector<PolarMap> maps;
  for (int t = 0; t < 4; ++t)
    maps.push_back(testmaps::sunSky(1.0 + 0.3 * t, 0.4 + 0.1 * t, 0.05, 500.0 * (t + 1)));
  maps.push_back(PolarMap(360, 90));  // a black frame too
  return maps;
}

TEST(StreamWriterAllocations, NoAllocationPerFrameAfterTheFirst) {
  const std::vector<PolarMap> maps = someMaps();
  for (Weighting weighting : {Weighting::Cells, Weighting::Equal})
    for (int mode = 0; mode < 3; ++mode) {  // layers + levels, levels, layers
      FrameProcessorOptions po;
      po.sample.count = 648;
      po.weighting = weighting;
      po.levels = layerBoundaries(648);
      FrameProcessor proc(po);
      LastMessageSink sink;
      sink.slots.reserve(64);
      StreamWriterOptions o;
      o.info.streamId = "a_stream_id_longer_than_sso";
      o.info.fps = 30.0f;
      o.info.filter = "fir";
      o.layers = mode != 1;
      o.levels = mode != 2;
      o.infoIntervalNs = 4 * kPeriod;  // StreamInfo again every fourth frame
      std::uint64_t clock = 0;
      o.clock = [&clock] { return clock; };
      StreamWriter writer(sink, o);
      // The frames first (the processor's own first frame allocates; it is not counted here)
      std::vector<FrameLights> frames;
      for (int t = 0; t < 12; ++t)
        frames.push_back(proc.process(maps[static_cast<std::size_t>(t) % maps.size()],
                                      static_cast<std::uint64_t>(t) * kPeriod));
      ASSERT_TRUE(writer.writeFrame(frames[0]).ok());
      const std::size_t messagesBefore = sink.messages;
      const std::size_t before = test::allocationCount.load();
      for (std::size_t t = 1; t < frames.size(); ++t) {
        clock += kPeriod;
        ASSERT_TRUE(writer.writeFrame(frames[t]).ok());
        writer.heartbeat();
      }
      EXPECT_EQ(test::allocationCount.load(), before)
          << weightingName(weighting) << " mode " << mode;
      // Every frame wrote its messages, and StreamInfo went out again at its cadence
      const std::size_t perFrame = (o.layers ? layerBoundaries(648).size() : 0) +
                                   (o.levels ? layerBoundaries(648).size() : 0) + 2;
      EXPECT_GE(sink.messages - messagesBefore, (frames.size() - 1) * perFrame);
    }
}

TEST(StreamWriterAllocations, AWholeListWithoutLevelsAllocatesNothingEither) {
  const std::vector<PolarMap> maps = someMaps();
  SampleOptions so;
  so.count = 216;
  LightSampler sampler(so);
  std::vector<LightSet> lists;
  for (const PolarMap& m : maps) lists.push_back(sampler.sample(m).lights);
  LastMessageSink sink;
  StreamWriterOptions o;
  o.info.streamId = "cam0";
  o.encoding = LightEncoding::Auto;
  StreamWriter writer(sink, o);
  ASSERT_TRUE(writer.writeFrame(lists[0], 0).ok());
  const std::size_t before = test::allocationCount.load();
  for (std::size_t t = 1; t < 20; ++t)
    ASSERT_TRUE(writer.writeFrame(lists[t % lists.size()], t * kPeriod).ok());
  EXPECT_EQ(test::allocationCount.load(), before);
}

// The writer's encoder is reused across frames of changing sizes and encodings: every message
// must still be what a fresh encoder (the free functions) gives for that frame.
TEST(StreamWriterAllocations, ReusedEncoderWritesTheBytesOfAFreshOne) {
  struct Capture final : MessageSink {
    bool write(std::string_view topic, std::span<const std::uint8_t> payload,
               std::uint64_t) override {
      got.push_back({std::string(topic), std::string(payload.begin(), payload.end())});
      return true;
    }
    std::vector<std::pair<std::string, std::string>> got;
  };
  const std::vector<PolarMap> maps = someMaps();
  Capture sink;
  StreamWriterOptions o;
  o.info.streamId = "cam0";
  o.info.fps = 30.0f;
  o.layers = true;
  o.levels = true;
  std::uint64_t clock = 1000;
  o.clock = [&clock] { return clock; };
  StreamWriter writer(sink, o);
  std::size_t frameIndex = 0;
  for (std::size_t n : {648u, 72u, 648u, 9u, 1944u}) {
    for (Weighting weighting : {Weighting::Cells, Weighting::Equal}) {
      FrameProcessorOptions po;
      po.sample.count = n;
      po.weighting = weighting;
      po.levels = layerBoundaries(n);
      FrameProcessor proc(po);
      const FrameLights& f =
          proc.process(maps[frameIndex % maps.size()], frameIndex * kPeriod);
      writer.setFilterDelayMs(0.5f * static_cast<float>(frameIndex));
      sink.got.clear();
      clock += kPeriod;
      ASSERT_TRUE(writer.writeFrame(f).ok());
      // What a fresh encoder gives for the same frame
      FrameMeta meta;
      meta.streamId = "cam0";
      meta.sequence = frameIndex;
      meta.captureTimeNs = f.captureTimeNs;
      meta.publishTimeNs = clock;
      meta.fps = 30.0f;
      meta.filter = "";  // the writer's info has no filter name
      meta.filterDelayMs = 0.5f * static_cast<float>(frameIndex);
      meta.sh = f.sh;
      std::vector<std::pair<std::string, std::string>> expected;
      const Result<std::vector<EncodedLayer>> layers = encodeFrame(f.lights, meta);
      ASSERT_TRUE(layers.ok());
      for (const EncodedLayer& l : layers.value()) expected.push_back({l.topic, l.bytes});
      std::vector<const LightSet*> lists;
      for (const LightLevel& l : f.levels) lists.push_back(&l.lights);
      const std::vector<float> errors = levelErrors(lists);
      for (std::size_t k = 0; k < f.levels.size(); ++k) {
        const Result<EncodedLayer> l =
            encodeLevel(f.levels[k].lights, static_cast<int>(k), n, errors[k], meta,
                        f.levels[k].extent);
        ASSERT_TRUE(l.ok());
        expected.push_back({l.value().topic, l.value().bytes});
      }
      // The frame's messages, between a possible StreamInfo first and the heartbeat last
      std::vector<std::pair<std::string, std::string>> frameMessages;
      for (const auto& m : sink.got)
        if (m.first != topicForInfo("cam0") && m.first != topicForHeartbeat("cam0"))
          frameMessages.push_back(m);
      ASSERT_EQ(frameMessages.size(), expected.size()) << "frame " << frameIndex;
      for (std::size_t k = 0; k < expected.size(); ++k) {
        EXPECT_EQ(frameMessages[k].first, expected[k].first);
        EXPECT_TRUE(frameMessages[k].second == expected[k].second)
            << "frame " << frameIndex << " message " << k << " (" << expected[k].first << ") "
            << frameMessages[k].second.size() << " vs " << expected[k].second.size() << " bytes, first difference at "
            << std::distance(expected[k].second.begin(),
                             std::mismatch(expected[k].second.begin(), expected[k].second.end(),
                                           frameMessages[k].second.begin(), frameMessages[k].second.end()).first);
      }
      ASSERT_EQ(sink.got.back().first, topicForHeartbeat("cam0"));
      ++frameIndex;
    }
  }
}

}  // namespace
}  // namespace ls::wire
