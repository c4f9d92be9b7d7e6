// StreamServer (server/stream): the frame loop writes exactly the lights the shared
// FrameProcessor computes for the same frames, and a Publisher sends exactly the messages a
// memory sink records, in order.
#include "ls/stream/stream_server.h"

#include <atomic>
#include <chrono>

#include <gtest/gtest.h>

#include "ls/capture/frame_source.h"
#include "ls/net/publisher.h"
#include "ls/net/subscriber.h"
#include "ls/wire/assembler.h"
#include "ls/wire/frame.h"
#include "ls/wire/topic.h"

namespace ls::stream {
namespace {

using namespace std::chrono_literals;

capture::CapturePipeline openSynth(const std::string& animation) {
  capture::SourceOptions so;
  so.fps = 21.0;
  so.pace = false;
  so.animation = animation;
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
    }
  }
  EXPECT_EQ(stats, 6);
  EXPECT_EQ(server.writer().counters().frames, 6u);
  EXPECT_EQ(pub.stats().dropped, 0u);
}

}  // namespace
}  // namespace ls::stream
