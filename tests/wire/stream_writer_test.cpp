// StreamWriter + FrameReceiver (common/wire): the messages a stream is made of, in order, and
// the transport-free receiving end fed with them: budgets, mailbox, segments, rejections.
#include "ls/wire/stream_writer.h"

#include <cmath>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ls/core/mapping.h"
#include "ls/wire/frame_receiver.h"
#include "wire/test_lights.h"

namespace ls::wire {
namespace {


struct FakeClock {
  std::uint64_t t = 1'000'000'000;
  std::function<std::uint64_t()> fn() {
    return [this] { return t; };
  }
};

StreamWriterOptions optionsWith(FakeClock& clock, std::string stream = "cam") {
  StreamWriterOptions o;
  o.info.streamId = std::move(stream);
  o.info.fps = 20.0f;
  o.info.method = "havran";
  o.info.filter = "fir";
  o.info.wallClockOffsetNs = 42;
  o.clock = clock.fn();
  return o;
}

TEST(StreamWriter, WritesInfoThenLayersThenHeartbeatInOrder) {
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, optionsWith(clock));
  ASSERT_TRUE(w.writeFrame(test::spreadLights(100), 7).ok());
  // StreamInfo, layers 0..2 (8, 24, 72, 100 -> 4 layers), heartbeat.
  ASSERT_EQ(sink.messages.size(), 6u);
  EXPECT_EQ(sink.messages[0].topic, topicForInfo("cam"));
  for (int k = 0; k < 4; ++k) EXPECT_EQ(sink.messages[1 + k].topic, topicForLayer("cam", k));
  EXPECT_EQ(sink.messages[5].topic, topicForHeartbeat("cam"));
  Result<StreamInfoData> info = decodeStreamInfo(bytesOf(sink.messages[0].payload));
  ASSERT_TRUE(info.ok()) << info.error();
  EXPECT_EQ(info->lightCount, 100u);
  EXPECT_EQ(info->layerBoundaries, layerBoundaries(100));
  EXPECT_EQ(info->wallClockOffsetNs, 42u);
  for (int k = 0; k < 4; ++k) {
    Result<DecodedLayer> l = decodeLayer(sink.messages[1 + k].payload);
    ASSERT_TRUE(l.ok()) << l.error();
    EXPECT_EQ(l->meta.sequence, 0u);
    EXPECT_EQ(l->meta.captureTimeNs, 7u);
    EXPECT_EQ(l->meta.publishTimeNs, clock.t);
    EXPECT_EQ(sink.messages[1 + k].logTimeNs, clock.t);
  }
  // The next frame: no StreamInfo (same stream, interval not passed), sequence 1.
  clock.t += 50'000'000;
  ASSERT_TRUE(w.writeFrame(test::spreadLights(100), 8).ok());
  ASSERT_EQ(sink.messages.size(), 11u);
  EXPECT_EQ(sink.messages[6].topic, topicForLayer("cam", 0));
  EXPECT_EQ(decodeLayer(sink.messages[6].payload)->meta.sequence, 1u);
  Result<HeartbeatData> hb = decodeHeartbeat(bytesOf(sink.messages[10].payload));
  ASSERT_TRUE(hb.ok());
  EXPECT_EQ(hb->sequence, 1u);
  EXPECT_EQ(w.counters().frames, 2u);
  EXPECT_EQ(w.counters().messages, 11u);
}

TEST(StreamWriter, RepeatsInfoAtItsCadenceAndOnChange) {
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, optionsWith(clock));
  auto infos = [&] {
    int n = 0;
    for (const auto& m : sink.messages) n += m.topic == topicForInfo("cam");
    return n;
  };
  for (int f = 0; f < 45; ++f, clock.t += 50'000'000) ASSERT_TRUE(w.writeFrame(test::spreadLights(24), 0).ok());
  EXPECT_EQ(infos(), 3);  // at 0 s, 1 s and 2 s of 2.2 s
  ASSERT_TRUE(w.writeFrame(test::spreadLights(30), 0).ok());  // the light count changed: at once
  EXPECT_EQ(infos(), 4);
  EXPECT_EQ(decodeStreamInfo(bytesOf(sink.messages.back().payload)).ok(), false);  // a heartbeat
}

TEST(StreamWriter, StatsCarryTheWritersCountersAndRoundTrip) {
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, optionsWith(clock));
  ASSERT_TRUE(w.writeFrame(test::spreadLights(24), 0).ok());
  StatsData s;
  s.framesSkipped = 3;
  s.fps = 19.5f;
  s.windowFrames = 20;
  s.stages = {{"sample", 40.0, 55.5}, {"write", 12.0, 20.0}};
  s.frameTimeUs = 60.0;
  s.authRefused = 4;
  s.subscriptionsRefused = 98976;
  s.singleChannelFrames = 41;
  ASSERT_TRUE(w.writeStats(s));
  const MemorySink::Message& m = sink.messages.back();
  EXPECT_EQ(m.topic, topicForStats("cam"));
  Result<StatsData> d = decodeStats(bytesOf(m.payload));
  ASSERT_TRUE(d.ok()) << d.error();
  EXPECT_EQ(d->streamId, "cam");
  EXPECT_EQ(d->framesPublished, 1u);
  EXPECT_EQ(d->framesSkipped, 3u);
  EXPECT_EQ(d->bytesPublished, w.counters().bytes - m.topic.size() - m.payload.size());
  EXPECT_FLOAT_EQ(d->fps, 19.5f);
  EXPECT_EQ(d->authRefused, 4u);
  EXPECT_EQ(d->subscriptionsRefused, 98976u);
  EXPECT_EQ(d->singleChannelFrames, 41u);
  ASSERT_EQ(d->stages.size(), 2u);
  EXPECT_EQ(d->stages[0].name, "sample");
  EXPECT_DOUBLE_EQ(d->stages[0].p99Us, 55.5);
  // Untrusted stats: garbage and non-finite times are refused.
  EXPECT_FALSE(decodeStats(bytesOf("\x08\x01garbage")).ok());
  s.frameTimeUs = std::nan("");
  MemorySink other;
  StreamWriter w2(other, optionsWith(clock));
  w2.writeStats(s);
  EXPECT_FALSE(decodeStats(bytesOf(other.messages.back().payload)).ok());
}

TEST(StreamWriter, BadStreamIdAndTooManyLightsWriteNothing) {
  MemorySink sink;
  FakeClock clock;
  StreamWriter bad(sink, optionsWith(clock, "no spaces"));
  EXPECT_FALSE(bad.writeFrame(test::spreadLights(8), 0).ok());
  EXPECT_TRUE(sink.messages.empty());
  StreamWriter w(sink, optionsWith(clock));
  LightSet huge;
  huge.direction.assign(kMaxLightCount + 1, glm::vec3(0, 0, 1));
  huge.rgb.assign(kMaxLightCount + 1, glm::vec3(1.0f));
  EXPECT_FALSE(w.writeFrame(huge, 0).ok());
  EXPECT_TRUE(sink.messages.empty());
  EXPECT_EQ(w.counters().frames, 0u);
}

TEST(TeeSink, EveryMessageReachesEverySinkInOrder) {
  MemorySink a, b;
  TeeSink tee;
  tee.add(a);
  tee.add(b);
  FakeClock clock;
  StreamWriter w(tee, optionsWith(clock));
  for (int f = 0; f < 3; ++f) ASSERT_TRUE(w.writeFrame(test::spreadLights(72), 0).ok());
  ASSERT_EQ(a.messages.size(), b.messages.size());
  for (std::size_t i = 0; i < a.messages.size(); ++i) {
    EXPECT_EQ(a.messages[i].topic, b.messages[i].topic);
    EXPECT_EQ(a.messages[i].payload, b.messages[i].payload);
  }
}

// Feeds every message of a sink to a receiver.
void feedAll(FrameReceiver& r, const MemorySink& sink, std::size_t from = 0) {
  for (std::size_t i = from; i < sink.messages.size(); ++i)
    r.feed(sink.messages[i].topic, bytesOf(sink.messages[i].payload), sink.messages[i].logTimeNs);
}

FrameReceiverOptions receiverFor(std::size_t lights = 0, int layers = 0) {
  FrameReceiverOptions o;
  o.stream = "cam";
  o.budget.lights = lights;
  o.budget.layers = layers;
  return o;
}

TEST(FrameReceiver, TakesExactlyTheBudgetAndTheWholeListMatchesTheWriter) {
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, optionsWith(clock));
  const LightSet lights = test::spreadLights(216, 2.0f);
  ASSERT_TRUE(w.writeFrame(lights, 5).ok());
  FrameReceiver all(receiverFor()), some(receiverFor(50));
  feedAll(all, sink);
  feedAll(some, sink);
  EXPECT_EQ(all.layers(), 4);
  EXPECT_EQ(some.layers(), 3);  // 50 lights need layers 0..2 (72)
  EXPECT_EQ(some.topics().size(), 3u + 3u);
  std::optional<ReceivedFrame> f = all.take(), g = some.take();
  ASSERT_TRUE(f && g);
  ASSERT_EQ(f->lights.size(), 216u);
  ASSERT_EQ(g->lights.size(), 50u);
  EXPECT_EQ(f->meta.captureTimeNs, 5u);
  // Quantisation: 16-bit octahedral directions (< 2e-4 rad), colours within 1 %.
  for (std::size_t i = 0; i < 216; ++i) {
    EXPECT_LT(glm::length(f->lights.direction[i] - lights.direction[i]), 2e-4f);
    EXPECT_NEAR(f->lights.rgb[i].y, lights.rgb[i].y, 0.01f * lights.rgb[i].y);
  }
  for (std::size_t i = 0; i < 50; ++i)
    EXPECT_NEAR(g->lights.rgb[i].y, f->lights.rgb[i].y * 216.0f / 50.0f, 1e-4f * g->lights.rgb[i].y);
  EXPECT_FALSE(all.take());  // handed out once
}

TEST(FrameReceiver, MailboxKeepsTheNewestAndCountsReplacedAndMissed) {
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, optionsWith(clock));
  FrameReceiver r(receiverFor());
  for (int f = 0; f < 5; ++f) ASSERT_TRUE(w.writeFrame(test::spreadLights(24), static_cast<std::uint64_t>(f)).ok());
  feedAll(r, sink);
  std::optional<ReceivedFrame> f = r.take();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->meta.sequence, 4u);
  EXPECT_EQ(r.stats().replaced, 4u);
  EXPECT_EQ(r.stats().heartbeats, 5u);
  const std::size_t from = sink.messages.size();
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(w.writeFrame(test::spreadLights(24), 0).ok());
  feedAll(r, sink, from);
  f = r.take();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->meta.sequence, 7u);
  EXPECT_EQ(r.stats().missedFrames, 2u);  // 5 and 6 were never handed out
  EXPECT_EQ(r.stats().replaced, 6u);      // ... but arrived whole: replaced, not lost
  EXPECT_EQ(r.stats().lostFrames, 0u);
}

// Missed = replaced + lost: frames whose layers never all arrived are lost (gaps in the
// sequence numbers of the complete frames), frames replaced in the mailbox are not.
TEST(FrameReceiver, SeparatesFramesLostFromFramesReplacedInTheMailbox) {
  MemorySink sink;
  FakeClock clock;
  StreamWriter w(sink, optionsWith(clock));
  FrameReceiver r(receiverFor());
  for (int f = 0; f < 10; ++f) ASSERT_TRUE(w.writeFrame(test::spreadLights(24), 0).ok());
  std::uint64_t taken = 0;
  for (const MemorySink::Message& m : sink.messages) {
    const TopicParts parts = parseTopic(m.topic);
    if (parts.kind == TopicKind::kLayer && parts.layer == 1) {
      // Layer 1 of frames 3 and 4 lost on the way: those frames never arrive whole.
      Result<DecodedLayer> l = decodeLayer(bytesOf(m.payload));
      ASSERT_TRUE(l.ok());
      if (l->meta.sequence == 3 || l->meta.sequence == 4) continue;
    }
    r.feed(m.topic, bytesOf(m.payload), m.logTimeNs);
    // The consumer takes frames 0, 1, 2 and then only every third one (a slow renderer).
    if (parts.kind == TopicKind::kLayer && parts.layer == 1) {
      Result<DecodedLayer> l = decodeLayer(bytesOf(m.payload));
      ASSERT_TRUE(l.ok());
      if (l->meta.sequence < 3 || l->meta.sequence % 3 == 2) {
        std::optional<ReceivedFrame> f = r.take();
        ASSERT_TRUE(f);
        EXPECT_EQ(f->meta.sequence, l->meta.sequence);
        ++taken;
      }
    }
  }
  // Taken: 0, 1, 2, 5, 8 (and 9 is left in the mailbox): 3, 4 lost, 6, 7 replaced.
  EXPECT_EQ(taken, 5u);
  EXPECT_EQ(r.stats().missedFrames, 4u);
  EXPECT_EQ(r.stats().lostFrames, 2u);
  EXPECT_EQ(r.stats().replaced, 2u);
}

TEST(FrameReceiver, FollowsANewStreamInfoAsANewSegment) {
  FakeClock clock;
  MemorySink a;
  StreamWriter first(a, optionsWith(clock));
  ASSERT_TRUE(first.writeFrame(test::spreadLights(216), 0).ok());
  ASSERT_TRUE(first.writeFrame(test::spreadLights(216), 0).ok());
  FrameReceiver r(receiverFor(72));
  feedAll(r, a);
  ASSERT_EQ(r.take()->lights.size(), 72u);
  ASSERT_TRUE(r.takeEvent().has_value());  // segment 0
  // A restarted server: 24 lights, standard, sequence from 0 again, another clock offset.
  MemorySink b;
  StreamWriterOptions o = optionsWith(clock);
  o.info.method = "standard";
  o.info.wallClockOffsetNs = 43;
  StreamWriter second(b, o);
  for (int f = 0; f < 3; ++f) ASSERT_TRUE(second.writeFrame(test::spreadLights(24), 0).ok());
  feedAll(r, b);
  std::optional<ReceivedFrame> f = r.take();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->lights.size(), 24u);
  EXPECT_EQ(f->lightCount, 24u);
  EXPECT_EQ(f->segment, 1u);
  EXPECT_EQ(f->meta.sequence, 2u);
  EXPECT_EQ(r.layers(), 2);
  EXPECT_EQ(r.stats().segments, 2u);
  std::optional<std::string> e = r.takeEvent();
  ASSERT_TRUE(e);
  EXPECT_NE(e->find("segment 1: new stream info: 24 lights in 2 layers, standard"),
            std::string::npos)
      << *e;
  EXPECT_FALSE(r.takeEvent());  // said once
  EXPECT_EQ(r.stats().missedFrames, 0u);  // a new segment is no gap
}

TEST(FrameReceiver, ASequenceGoingBackStartsASegmentEvenWithTheSameInfo) {
  FakeClock clock;
  MemorySink a;
  StreamWriter w(a, optionsWith(clock));
  for (int f = 0; f < 10; ++f) ASSERT_TRUE(w.writeFrame(test::spreadLights(24), 0).ok());
  FrameReceiver r(receiverFor());
  feedAll(r, a);
  ASSERT_EQ(r.take()->meta.sequence, 9u);
  MemorySink b;
  StreamWriter again(b, optionsWith(clock));  // same StreamInfo, sequence from 0
  ASSERT_TRUE(again.writeFrame(test::spreadLights(24), 0).ok());
  feedAll(r, b);
  std::optional<ReceivedFrame> f = r.take();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->meta.sequence, 0u);
  EXPECT_EQ(f->segment, 1u);
  // A cache re-send of the frame just handed out is stale, not a restart.
  feedAll(r, b);
  EXPECT_FALSE(r.take());
  EXPECT_EQ(r.segment(), 1u);
}

TEST(FrameReceiver, CountsEveryRejectionByReason) {
  FakeClock clock;
  MemorySink sink;
  StreamWriter w(sink, optionsWith(clock));
  ASSERT_TRUE(w.writeFrame(test::spreadLights(24), 0).ok());
  FrameReceiver r(receiverFor());
  // A layer before any StreamInfo.
  r.feed(sink.messages[1].topic, bytesOf(sink.messages[1].payload), 0);
  EXPECT_EQ(r.stats().rejected[static_cast<std::size_t>(RejectReason::kNoInfo)], 1u);
  feedAll(r, sink);
  // Malformed payloads, a layer on another layer's topic, another stream, an unknown topic.
  r.feed(topicForLayer("cam", 0), bytesOf("not protobuf at all"), 0);
  r.feed(topicForLayer("cam", 1), bytesOf(sink.messages[1].payload), 0);
  r.feed(topicForLayer("other", 0), bytesOf(sink.messages[1].payload), 0);
  r.feed("ls1/cam/whatever/", bytesOf(""), 0);
  r.feed(topicForInfo("cam"), bytesOf("\xff\xff"), 0);
  const auto& rej = r.stats().rejected;
  EXPECT_EQ(rej[static_cast<std::size_t>(RejectReason::kMalformed)], 2u);
  EXPECT_EQ(rej[static_cast<std::size_t>(RejectReason::kWrongLayer)], 1u);
  EXPECT_EQ(rej[static_cast<std::size_t>(RejectReason::kUnknownTopic)], 2u);
  EXPECT_EQ(r.stats().rejectedTotal(), 6u);
  EXPECT_NE(r.stats().describeRejections().find("6 rejected: 2 malformed"), std::string::npos)
      << r.stats().describeRejections();
  // The valid frame is still there.
  ASSERT_TRUE(r.take());
}

}  // namespace
}  // namespace ls::wire
