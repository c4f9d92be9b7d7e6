// The environment image from the stream server (StreamServerOptions::backdropHz): written only
// while the sink takes its topic, at most backdropHz, as the picture of the frame just written,
// forgotten by the sink once when it stops being taken, never with backdropHz 0. It comes
// before the frame it shows, so a node has it when that frame arrives.
#include <atomic>
#include <chrono>
#include <functional>

#include <gtest/gtest.h>

#include "ls/capture/frame_source.h"
#include "ls/stream/stream_server.h"
#include "ls/wire/environment.h"
#include "ls/wire/topic.h"

namespace ls::stream {
namespace {

using Clock = std::chrono::steady_clock;

capture::CapturePipeline openSynth() {
  capture::SourceOptions so;
  so.fps = 21.0;
  so.pace = false;
  auto source = capture::openSource("synth:" + std::string(LS_DATA_DIR) + "/hdri/sunset.exr", so);
  EXPECT_TRUE(source.ok()) << source.error();
  auto pipeline =
      capture::CapturePipeline::open(std::move(source.value()), std::nullopt, std::nullopt);
  EXPECT_TRUE(pipeline.ok()) << pipeline.error();
  return std::move(pipeline.value());
}

StreamServerOptions options(double hz) {
  StreamServerOptions o;
  o.processing.sample = {72, Method::Standard, Pattern::Sobol};
  o.fps = 21.0;
  o.pace = false;
  o.logStats = false;
  o.info.streamId = "cam";
  o.backdropHz = hz;
  return o;
}

// A sink whose demand for the backdrop topic the test switches; it keeps what it is sent and
// the topics it is told to forget.
class DemandSink final : public wire::MessageSink {
 public:
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t t) override {
    return memory.write(topic, payload, t);
  }
  bool wants(std::string_view topic) const override {
    return wire::parseTopic(topic).kind != wire::TopicKind::kBackdrop || backdrop;
  }
  void forget(std::string_view topic) override { forgotten.emplace_back(topic); }
  int backdrops() const {
    int n = 0;
    for (const auto& m : memory.messages)
      n += wire::parseTopic(m.topic).kind == wire::TopicKind::kBackdrop;
    return n;
  }
  wire::MemorySink memory;
  bool backdrop = true;
  std::vector<std::string> forgotten;
};

TEST(StreamBackdrop, WrittenWhileTakenAtMostItsRateThenForgotten) {
  capture::CapturePipeline pipeline = openSynth();
  DemandSink sink;
  StreamServer server(pipeline, sink, options(2.0));
  const Clock::time_point start = Clock::now();
  for (int k = 0; k < 6; ++k) ASSERT_TRUE(server.step().value());
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const int taken = sink.backdrops();
  EXPECT_GE(taken, 1);  // the first frame taken writes one at once
  EXPECT_LE(taken, 1 + static_cast<int>(seconds * 2.0));  // then at most 2 Hz
  // It is the picture of the frame written just after it, and decodes within the bound.
  std::uint64_t lastFrame = 0;
  for (const auto& m : sink.memory.messages) {
    const wire::TopicParts p = wire::parseTopic(m.topic);
    if (p.kind == wire::TopicKind::kHeartbeat) ++lastFrame;
    if (p.kind != wire::TopicKind::kBackdrop) continue;
    EXPECT_LE(m.payload.size(), wire::kMaxEnvironmentMessageBytes);
    auto e = wire::decodeEnvironment(wire::bytesOf(m.payload));
    ASSERT_TRUE(e.ok()) << e.error();
    EXPECT_EQ(e->streamId, "cam");
    EXPECT_EQ(e->sequence, lastFrame);  // before frame `sequence` (and its heartbeat)
    EXPECT_EQ(e->width, wire::kEnvironmentWidth);
  }
  // No longer taken: forgotten once, nothing more written.
  sink.backdrop = false;
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(server.step().value());
  EXPECT_EQ(sink.backdrops(), taken);
  EXPECT_EQ(sink.forgotten, std::vector<std::string>{wire::topicForBackdrop("cam")});
  // Taken again: at once, not a period later.
  sink.backdrop = true;
  ASSERT_TRUE(server.step().value());
  EXPECT_EQ(sink.backdrops(), taken + 1);
}

TEST(StreamBackdrop, NoneWhenUntakenOrOff) {
  for (const bool takes : {false, true}) {
    capture::CapturePipeline pipeline = openSynth();
    DemandSink sink;
    sink.backdrop = takes;
    StreamServer server(pipeline, sink, options(takes ? 0.0 : 1.0));
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(server.step().value());
    EXPECT_EQ(sink.backdrops(), 0) << (takes ? "off" : "untaken");
    EXPECT_TRUE(sink.forgotten.empty());
  }
}

}  // namespace
}  // namespace ls::stream
