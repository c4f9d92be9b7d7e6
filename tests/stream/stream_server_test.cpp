// StreamServer (server/stream): the frame loop writes exactly the lights the shared
// FrameProcessor computes for the same frames, and a Publisher sends exactly the messages a
// memory sink records, in order.
#include "ls/stream/stream_server.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>

#include <gtest/gtest.h>

#include "ls/capture/frame_source.h"
#include "ls/io/image_io.h"
#include "ls/net/publisher.h"
#include "ls/net/subscriber.h"
#include "ls/wire/assembler.h"
#include "ls/wire/frame.h"
#include "ls/wire/topic.h"

namespace ls::stream {
namespace {

using namespace std::chrono_literals;

// hostClock false: frame times t / fps, so that the served and the direct run's temporal
// filters see the same steps however long each frame took to render.
capture::CapturePipeline openSynth(const std::string& animation, bool hostClock = false) {
  capture::SourceOptions so;
  so.fps = 21.0;
  so.pace = false;
  so.animation = animation;
  so.hostClock = hostClock;
  auto source = capture::openSource("synth:" + std::string(LS_DATA_DIR) + "/hdri/sunset.exr", so);
  EXPECT_TRUE(source.ok()) << source.error();
  auto pipeline = capture::CapturePipeline::open(std::move(source.value()), std::nullopt,
                                                 std::nullopt);
  EXPECT_TRUE(pipeline.ok()) << pipeline.error();
  return std::move(pipeline.value());
}

StreamServerOptions serverOptions(std::uint64_t frames) {
  StreamServerOptions o;
  o.processing.sample = {216, Method::Havran, Pattern::HaltonRelaxed};
  o.processing.filter.kind = FilterKind::PaperFir21Hz;
  o.fps = 21.0;
  o.pace = false;
  o.frames = frames;
  o.logStats = false;
  o.info.streamId = "cam";
  return o;
}

// The decoded whole list of frame `seq` among a sink's messages.
LightSet decodedFrame(const wire::MemorySink& sink, std::uint64_t seq) {
  wire::FrameAssembler a;
  for (const auto& m : sink.messages) {
    if (wire::parseTopic(m.topic).kind != wire::TopicKind::kLayer) continue;
    Result<wire::DecodedLayer> l = wire::decodeLayer(m.payload);
    EXPECT_TRUE(l.ok()) << l.error();
    if (l->meta.sequence == seq) a.add(std::move(l.value()));
  }
  std::optional<wire::AssembledFrame> f = a.frame();
  return f ? f->lights : LightSet{};
}

TEST(StreamServer, WritesTheLightsOfTheSharedFrameProcessor) {
  constexpr std::uint64_t kFrames = 8;
  capture::CapturePipeline served = openSynth("rotate");
  wire::MemorySink sink;
  StreamServer server(served, sink, serverOptions(kFrames));
  std::atomic<bool> stop{false};
  Result<StreamServerSummary> done = server.run(stop);
  ASSERT_TRUE(done.ok()) << done.error();
  EXPECT_EQ(done->frames, kFrames);

  // The same source and options through FrameProcessor by hand, encoded the same way.
  capture::CapturePipeline direct = openSynth("rotate");
  FrameProcessorOptions po = serverOptions(kFrames).processing;
  po.filter.fps = 21.0;
  FrameProcessor processor(po);
  for (std::uint64_t k = 0; k < kFrames; ++k) {
    std::optional<capture::CapturedFrame> f = direct.next();
    ASSERT_TRUE(f);
    const FrameLights& want = processor.process(f->map, f->capture_time_ns);
    wire::FrameMeta meta;
    meta.streamId = "cam";
    meta.sequence = k;
    Result<std::vector<wire::EncodedLayer>> layers = wire::encodeFrame(want.lights, meta);
    ASSERT_TRUE(layers.ok());
    wire::MemorySink expected;
    for (const auto& l : layers.value()) expected.write(l.topic, wire::bytesOf(l.bytes), 0);
    const LightSet got = decodedFrame(sink, k), ref = decodedFrame(expected, k);
    ASSERT_EQ(got.size(), 216u);
    ASSERT_EQ(ref.size(), 216u);
    for (std::size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got.direction[i], ref.direction[i]) << "frame " << k << " light " << i;
      ASSERT_EQ(got.rgb[i], ref.rgb[i]) << "frame " << k << " light " << i;
    }
  }
}

TEST(StreamServer, PublisherSendsExactlyWhatAMemorySinkRecords) {
  net::Context context;  // outlives the publisher and subscriber below
  auto bound = net::Publisher::bind(context, "inproc://stream-server-test");
  ASSERT_TRUE(bound.ok()) << bound.error();
  net::Publisher& pub = *bound.value();
  auto connected = net::Subscriber::connect(context, pub.endpoint());
  ASSERT_TRUE(connected.ok()) << connected.error();
  net::Subscriber& sub = *connected.value();
  ASSERT_TRUE(sub.subscribe("").ok());
  for (int k = 0; k < 200 && pub.stats().subscriptions == 0; ++k) pub.pump(10ms);
  ASSERT_EQ(pub.stats().subscriptions, 1u);

  capture::CapturePipeline pipeline = openSynth("");
  wire::MemorySink memory;
  wire::TeeSink tee;
  tee.add(memory);
  tee.add(pub);
  StreamServerOptions o = serverOptions(6);
  o.statsInterval = 0ms;  // a Stats message after every frame, so they are compared too
  o.statsExtra = [](wire::StatsData& st) { st.subscriptionsRefused = 12345; };
  StreamServer server(pipeline, tee, o, [&pub](std::chrono::milliseconds w) { pub.pump(w); });
  std::atomic<bool> stop{false};
  ASSERT_TRUE(server.run(stop).ok());
  std::vector<net::Message> received;
  while (std::optional<net::Message> m = sub.receive(200ms)) received.push_back(std::move(*m));
  ASSERT_EQ(received.size(), memory.messages.size());
  int stats = 0;
  for (std::size_t i = 0; i < received.size(); ++i) {
    EXPECT_EQ(received[i].topic, memory.messages[i].topic) << i;
    EXPECT_EQ(std::string(received[i].payload.begin(), received[i].payload.end()),
              memory.messages[i].payload)
        << i;
    if (wire::parseTopic(memory.messages[i].topic).kind == wire::TopicKind::kStats) {
      ++stats;
      Result<wire::StatsData> s = wire::decodeStats(wire::bytesOf(memory.messages[i].payload));
      ASSERT_TRUE(s.ok()) << s.error();
      EXPECT_EQ(s->stages.size(), 5u);
      EXPECT_EQ(s->subscriptionsRefused, 12345u);  // what the caller adds travels too
      EXPECT_GT(s->frameTimeUs, 0.0);
      EXPECT_EQ(s->singleChannelFrames, 0u);  // the sunset map's sun is red, not red only
    }
  }
  EXPECT_EQ(stats, 6);
  EXPECT_EQ(server.writer().counters().frames, 6u);
  EXPECT_EQ(pub.stats().dropped, 0u);
}

// A camera whose sun has its power in one channel (here the map's sun is blue only): every
// frame is counted, in the server and in its Stats; the warning is the monitor's, once.
TEST(StreamServer, CountsTheFramesWithASingleChannelHotRegionInStats) {
  Image sky;
  sky.width = 512;
  sky.height = 256;
  sky.rgb.assign(3 * 512 * 256, 0.0f);
  for (std::size_t k = 0; k < sky.rgb.size(); k += 3) {
    sky.rgb[k] = 0.5f;
    sky.rgb[k + 1] = 0.6f;
    sky.rgb[k + 2] = 0.9f;
  }
  for (int y = 60; y < 66; ++y)
    for (int x = 304; x < 310; ++x) {
      float* p = sky.pixel(x, y);
      p[0] = p[1] = 0.0f;
      p[2] = 5000.0f;
    }
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("ls-blue-sun-" + std::to_string(::getpid()) + ".exr");
  ASSERT_TRUE(writeImage(path, sky).ok());
  capture::SourceOptions so;
  so.fps = 21.0;
  so.pace = false;
  auto source = capture::openSource("synth:" + path.string(), so);
  ASSERT_TRUE(source.ok()) << source.error();
  auto pipeline = capture::CapturePipeline::open(std::move(source.value()), std::nullopt,
                                                 std::nullopt);
  ASSERT_TRUE(pipeline.ok()) << pipeline.error();
  wire::MemorySink sink;
  StreamServerOptions o = serverOptions(4);
  o.statsInterval = 0ms;
  StreamServer server(pipeline.value(), sink, o);
  std::atomic<bool> stop{false};
  ASSERT_TRUE(server.run(stop).ok());
  std::filesystem::remove(path);
  EXPECT_EQ(server.channelCheck().framesSeen(), 4u);
  ASSERT_FALSE(server.channelCheck().regions().empty());
  EXPECT_EQ(server.channelCheck().regions().front().channel, 2);
  std::vector<std::uint64_t> counts;
  for (const auto& m : sink.messages) {
    if (wire::parseTopic(m.topic).kind != wire::TopicKind::kStats) continue;
    Result<wire::StatsData> st = wire::decodeStats(wire::bytesOf(m.payload));
    ASSERT_TRUE(st.ok()) << st.error();
    counts.push_back(st->singleChannelFrames);
  }
  EXPECT_EQ(counts, (std::vector<std::uint64_t>{1, 2, 3, 4}));
}

// Schema 1.4: with the synthetic camera stamping the host clock, every Stats message carries
// the latency from capture: one frame per window here, so p50 = p99 = that frame's publish time
// minus its capture time, which lies between its processing (sample at least) and the whole of
// its capture + frame stages. With the camera's own times (from 0): none.
TEST(StreamServer, StatsCarryTheLatencyFromCaptureOnTheHostClock) {
  for (const bool hostClock : {true, false}) {
    capture::CapturePipeline served = openSynth("static", hostClock);
    wire::MemorySink sink;
    StreamServerOptions o = serverOptions(5);
    o.statsInterval = 0ms;
    StreamServer server(served, sink, o);
    std::atomic<bool> stop{false};
    ASSERT_TRUE(server.run(stop).ok());
    int stats = 0;
    for (const auto& m : sink.messages) {
      if (wire::parseTopic(m.topic).kind != wire::TopicKind::kStats) continue;
      Result<wire::StatsData> st = wire::decodeStats(wire::bytesOf(m.payload));
      ASSERT_TRUE(st.ok()) << st.error();
      ++stats;
      if (!hostClock) {
        EXPECT_EQ(st->captureToPublishP50Us, 0.0);
        EXPECT_EQ(st->captureToPublishP99Us, 0.0);
        continue;
      }
      ASSERT_EQ(st->windowFrames, 1u);
      ASSERT_EQ(st->stages[0].name, "capture");
      ASSERT_EQ(st->stages[1].name, "sample");
      ASSERT_EQ(st->stages.back().name, "frame");
      const double latency = st->captureToPublishP50Us;
      EXPECT_EQ(st->captureToPublishP99Us, latency);
      EXPECT_GE(latency, st->stages[1].medianUs - 1.0);
      EXPECT_LE(latency, st->stages[0].medianUs + st->stages.back().medianUs + 1.0);
    }
    EXPECT_EQ(stats, 5) << "hostClock " << hostClock;
  }
}

// Work only for what is taken: with one subscriber on level 2 (72 lights) alone, the server
// computes that level and nothing else, says so in Stats, and publishes no other list.
TEST(StreamServer, ComputesOnlyWhatSubscribersTake) {
  net::Context context;
  auto bound = net::Publisher::bind(context, "inproc://stream-server-demand");
  ASSERT_TRUE(bound.ok()) << bound.error();
  net::Publisher& pub = *bound.value();
  auto connected = net::Subscriber::connect(context, pub.endpoint());
  ASSERT_TRUE(connected.ok()) << connected.error();
  net::Subscriber& sub = *connected.value();
  ASSERT_TRUE(sub.subscribe(wire::topicForLevel("cam", 2)).ok());
  ASSERT_TRUE(sub.subscribe(wire::topicForStats("cam")).ok());
  for (int k = 0; k < 200 && pub.stats().subscriptions < 2; ++k) pub.pump(10ms);
  ASSERT_EQ(pub.stats().subscriptions, 2u);
  EXPECT_TRUE(pub.wants(wire::topicForLevel("cam", 2)));
  EXPECT_FALSE(pub.wants(wire::topicForLevel("cam", 1)));
  EXPECT_FALSE(pub.wants(wire::topicForLayer("cam", 0)));

  capture::CapturePipeline pipeline = openSynth("");
  StreamServerOptions o = serverOptions(4);
  o.processing.weighting = Weighting::Cells;
  o.publishLayers = true;
  o.publishLevels = true;
  o.statsInterval = 0ms;
  StreamServer server(pipeline, pub, o, [&pub](std::chrono::milliseconds w) { pub.pump(w); });
  std::atomic<bool> stop{false};
  ASSERT_TRUE(server.run(stop).ok());
  int levels = 0, stats = 0;
  while (std::optional<net::Message> m = sub.receive(200ms)) {
    const wire::TopicParts parts = wire::parseTopic(m->topic);
    if (parts.kind == wire::TopicKind::kLevel) {
      EXPECT_EQ(parts.level, 2);
      ++levels;
    }
    if (parts.kind == wire::TopicKind::kStats) {
      ++stats;
      Result<wire::StatsData> st = wire::decodeStats(m->payload);
      ASSERT_TRUE(st.ok()) << st.error();
      EXPECT_TRUE(st->demandReported);
      EXPECT_FALSE(st->layersComputed);
      EXPECT_EQ(st->levelsComputed, (std::vector<std::uint32_t>{72}));
    }
  }
  EXPECT_EQ(levels, 4);
  EXPECT_EQ(stats, 4);
  // Nothing else was published: the publisher's per-topic counters hold no layer, no other level.
  for (const auto& [topic, counters] : pub.sentPerTopic()) {
    const wire::TopicParts parts = wire::parseTopic(topic);
    EXPECT_NE(parts.kind, wire::TopicKind::kLayer) << topic;
    if (parts.kind == wire::TopicKind::kLevel) {
      EXPECT_EQ(parts.level, 2) << topic;
    }
  }
}

// `serve --weights cells`: every level of the shared FrameProcessor's cell-weighted, per-level
// filtered lists, on its own topic, and a "cells" stage in Stats; `both` adds the layers.
TEST(StreamServer, WritesTheCellLevelsOfTheSharedFrameProcessor) {
  constexpr std::uint64_t kFrames = 2;
  for (const bool both : {false, true}) {
    capture::CapturePipeline served = openSynth("rotate");
    wire::MemorySink sink;
    StreamServerOptions o = serverOptions(kFrames);
    o.processing.weighting = Weighting::Cells;
    o.publishLayers = both;
    o.publishLevels = true;
    o.statsInterval = 0ms;
    StreamServer server(served, sink, o);
    std::atomic<bool> stop{false};
    ASSERT_TRUE(server.run(stop).ok());

    capture::CapturePipeline direct = openSynth("rotate");
    FrameProcessorOptions po = o.processing;
    po.filter.fps = 21.0;
    po.levels = wire::layerBoundaries(216);
    FrameProcessor processor(po);
    const std::vector<std::size_t> ends = wire::layerBoundaries(216);
    int layerMessages = 0, statsMessages = 0;
    for (const auto& m : sink.messages) {
      const wire::TopicParts parts = wire::parseTopic(m.topic);
      if (parts.kind == wire::TopicKind::kLayer) ++layerMessages;
      if (parts.kind == wire::TopicKind::kStats) {
        ++statsMessages;
        Result<wire::StatsData> st = wire::decodeStats(wire::bytesOf(m.payload));
        ASSERT_TRUE(st.ok()) << st.error();
        ASSERT_EQ(st->stages.size(), 6u);
        EXPECT_EQ(st->stages[3].name, "cells");
        EXPECT_GT(st->stages[3].medianUs, 0.0);
        EXPECT_GE(st->stages[3].p99Us, st->stages[3].medianUs);
        EXPECT_EQ(st->stages.back().name, "frame");
      }
    }
    EXPECT_EQ(layerMessages, both ? static_cast<int>(kFrames * ends.size()) : 0);
    EXPECT_EQ(statsMessages, static_cast<int>(kFrames));
    for (std::uint64_t k = 0; k < kFrames; ++k) {
      std::optional<capture::CapturedFrame> f = direct.next();
      ASSERT_TRUE(f);
      const FrameLights& want = processor.process(f->map, f->capture_time_ns);
      ASSERT_EQ(want.levels.size(), ends.size());
      for (std::size_t level = 0; level < ends.size(); ++level) {
        wire::FrameMeta meta;
        meta.streamId = "cam";
        meta.sequence = k;
        Result<wire::EncodedLayer> enc =
            wire::encodeLevel(want.levels[level].lights, static_cast<int>(level), 216, 0.0f, meta);
        ASSERT_TRUE(enc.ok()) << enc.error();
        Result<wire::DecodedLayer> ref = wire::decodeLayer(enc->bytes);
        ASSERT_TRUE(ref.ok());
        const std::string topic = wire::topicForLevel("cam", static_cast<int>(level));
        bool found = false;
        for (const auto& m : sink.messages) {
          if (m.topic != topic) continue;
          Result<wire::DecodedLayer> got = wire::decodeLayer(m.payload);
          ASSERT_TRUE(got.ok()) << got.error();
          if (got->meta.sequence != k) continue;
          found = true;
          ASSERT_EQ(got->lights.size(), ends[level]);
          EXPECT_EQ(got->lights.direction, ref->lights.direction) << "frame " << k;
          EXPECT_EQ(got->lights.rgb, ref->lights.rgb) << "frame " << k;
          ASSERT_TRUE(got->meta.sh.has_value());
        }
        EXPECT_TRUE(found) << "frame " << k << " level " << level;
      }
    }
  }
}

}  // namespace
}  // namespace ls::stream

namespace ls::stream {
namespace {

// A synthetic source that ends after `frames` frames, or fails for good then (`fail`).
class EndingSource : public capture::FrameSource {
 public:
  EndingSource(std::unique_ptr<capture::FrameSource> inner, std::uint64_t frames, bool fail)
      : inner_(std::move(inner)), left_(frames), fail_(fail) {}
  Result<std::optional<capture::RawFrame>> next() override {
    if (left_ == 0) {
      if (fail_) return Error{"the cable is out"};
      return std::optional<capture::RawFrame>{};
    }
    --left_;
    return inner_->next();
  }
  bool fatal() const override { return fail_ && left_ == 0; }
  std::string describe() const override { return "ending " + inner_->describe(); }
  capture::SourceStats stats() const override { return inner_->stats(); }
  double fps() const override { return inner_->fps(); }
  const capture::FisheyeLens* ownLens() const override { return inner_->ownLens(); }
  const capture::Response* ownResponse() const override { return inner_->ownResponse(); }

 private:
  std::unique_ptr<capture::FrameSource> inner_;
  std::uint64_t left_;
  bool fail_;
};

capture::CapturePipeline openEnding(std::uint64_t frames, bool fail) {
  capture::SourceOptions so;
  so.fps = 21.0;
  so.pace = false;
  so.animation = "rotate";
  auto source = capture::openSource("synth:" + std::string(LS_DATA_DIR) + "/hdri/sunset.exr", so);
  EXPECT_TRUE(source.ok()) << source.error();
  auto pipeline = capture::CapturePipeline::open(
      std::make_unique<EndingSource>(std::move(source.value()), frames, fail), std::nullopt,
      std::nullopt);
  EXPECT_TRUE(pipeline.ok()) << pipeline.error();
  return std::move(pipeline.value());
}

// The topics of a sink's per-frame messages (layers, levels, heartbeats), in order; not Stats
// and StreamInfo, which are also sent once a second (their count depends on the run's speed).
std::vector<std::string> lightTopics(const wire::MemorySink& sink) {
  std::vector<std::string> out;
  for (const auto& m : sink.messages) {
    const wire::TopicKind kind = wire::parseTopic(m.topic).kind;
    if (kind != wire::TopicKind::kStats && kind != wire::TopicKind::kInfo) out.push_back(m.topic);
  }
  return out;
}

struct Served {
  StreamServerSummary summary;
  std::vector<std::string> topics;
  std::vector<LightSet> frames;  ///< the decoded whole list of every written frame
  std::string error;
};

// Same frames, lights bit for bit, and the same messages in the same order.
void expectSameOutput(const Served& one, const Served& two, const std::string& what) {
  EXPECT_EQ(one.topics, two.topics) << what;
  ASSERT_EQ(one.frames.size(), two.frames.size()) << what;
  for (std::size_t k = 0; k < one.frames.size(); ++k) {
    ASSERT_EQ(one.frames[k].size(), two.frames[k].size()) << what << " frame " << k;
    for (std::size_t i = 0; i < one.frames[k].size(); ++i) {
      ASSERT_EQ(one.frames[k].direction[i], two.frames[k].direction[i]) << what << " " << k;
      ASSERT_EQ(one.frames[k].rgb[i], two.frames[k].rgb[i]) << what << " " << k;
    }
  }
}

Served runWith(capture::CapturePipeline pipeline, int threads, StreamServerOptions o,
            const std::function<bool(std::uint64_t)>& stopAfter = {}) {
  o.threads = threads;
  o.processing.levels = {};
  wire::MemorySink sink;
  std::atomic<bool> stop{false};
  StreamServer* self = nullptr;
  StreamServer server(pipeline, sink, o, [&](std::chrono::milliseconds) {
    if (stopAfter && stopAfter(self->writer().counters().frames)) stop.store(true);
  });
  self = &server;
  Result<StreamServerSummary> done = server.run(stop);
  Served r;
  if (done) {
    r.summary = done.value();
  } else {
    r.error = done.error();
  }
  r.topics = lightTopics(sink);
  for (std::uint64_t k = 0; k < server.writer().counters().frames; ++k) {
    r.frames.push_back(decodedFrame(sink, k));
  }
  return r;
}

TEST(StreamServer, TwoThreadsWriteExactlyWhatOneThreadWrites) {
  // Frame limit, levels and layers: the same messages in the same order.
  for (bool levels : {false, true}) {
    StreamServerOptions o = serverOptions(7);
    o.publishLevels = levels;
    const Served one = runWith(openSynth("rotate"), 1, o);
    const Served two = runWith(openSynth("rotate"), 2, o);
    ASSERT_TRUE(one.error.empty() && two.error.empty()) << one.error << two.error;
    EXPECT_EQ(one.summary.frames, 7u);
    EXPECT_EQ(two.summary.frames, 7u);
    EXPECT_FALSE(two.summary.stoppedBySignal);
    expectSameOutput(one, two, levels ? "levels" : "layers");
  }
}

TEST(StreamServer, TwoThreadsEndWithTheSourceAndReportItsError) {
  for (bool fail : {false, true}) {
    const Served one = runWith(openEnding(5, fail), 1, serverOptions(0));
    const Served two = runWith(openEnding(5, fail), 2, serverOptions(0));
    ASSERT_TRUE(one.error.empty() && two.error.empty()) << one.error << two.error;
    EXPECT_EQ(one.summary.frames, 5u);
    EXPECT_EQ(two.summary.frames, 5u);
    EXPECT_EQ(one.summary.sourceError, two.summary.sourceError);
    EXPECT_EQ(!two.summary.sourceError.empty(), fail) << two.summary.sourceError;
    expectSameOutput(one, two, fail ? "failing source" : "ending source");
  }
}

TEST(StreamServer, TwoThreadsStopOnTheFlagWithEveryWrittenFrameWhole) {
  // Stop raised from the idle callback once 3 frames are written (as SIGTERM raises it): the
  // loop ends, reports the signal, and every frame it wrote is complete (a frame captured
  // ahead is dropped, never half written).
  for (bool pace : {false, true}) {
    StreamServerOptions o = serverOptions(0);
    o.pace = pace;
    o.fps = 200.0;
    const Served two = runWith(openSynth("rotate"), 2, o,
                            [](std::uint64_t written) { return written >= 3; });
    ASSERT_TRUE(two.error.empty()) << two.error;
    EXPECT_TRUE(two.summary.stoppedBySignal);
    EXPECT_GE(two.summary.frames, 3u);
    EXPECT_LE(two.summary.frames, 4u);
    StreamServerOptions limited = o;  // one thread, as many frames: the same frames
    limited.frames = two.summary.frames;
    const Served one = runWith(openSynth("rotate"), 1, limited);
    expectSameOutput(one, two, pace ? "paced" : "unpaced");
  }
}

}  // namespace
}  // namespace ls::stream
