// FrameReceiver against hostile or broken senders (issue 9): an absurd sequence number, lights
// that do not sum to the frame's total_rgb, a payload whose stream id or layer differs from its
// topic, rescaling that would overflow. Each is refused, counted by reason, and the valid
// stream around it goes on.
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "lightstream/v1/lightstream.pb.h"
#include "ls/core/mapping.h"
#include "ls/wire/frame.h"
#include "ls/wire/frame_receiver.h"
#include "wire/test_lights.h"

namespace ls::wire {
namespace {

constexpr std::size_t kN = 24;  // two layers: 8 + 16 lights


std::span<const std::uint8_t> bytesOf(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

struct Stream {
  FrameReceiver rx;
  std::uint64_t nowNs = 1'000'000'000;
  explicit Stream(ReceiverBudget budget = {}, std::size_t n = kN)
      : rx(FrameReceiverOptions{"s", budget, 1.0}) {
    StreamInfoData info;
    info.streamId = "s";
    info.lightCount = n;
    info.layerBoundaries = layerBoundaries(n);
    info.fps = 20.0f;
    info.method = "havran";
    const std::string bytes = encodeStreamInfo(info);
    rx.feed(topicForInfo("s"), bytesOf(bytes), nowNs);
  }
  std::vector<EncodedLayer> encode(std::uint64_t seq, const LightSet& lights,
                                   LightEncoding encoding = LightEncoding::Auto) {
    FrameMeta meta;
    meta.streamId = "s";
    meta.sequence = seq;
    meta.fps = 20.0f;
    meta.encoding = encoding;
    Result<std::vector<EncodedLayer>> layers = encodeFrame(lights, meta);
    EXPECT_TRUE(layers.ok()) << (layers.ok() ? "" : layers.error());
    return layers.ok() ? layers.value() : std::vector<EncodedLayer>{};
  }
  void feed(const std::vector<EncodedLayer>& layers, int only = -1) {
    nowNs += 50'000'000;  // 20 fps
    for (const EncodedLayer& l : layers)
      if (only < 0 || l.layer == only) rx.feed(l.topic, bytesOf(l.bytes), nowNs);
  }
  std::uint64_t rejected(RejectReason r) const {
    return rx.stats().rejected[static_cast<std::size_t>(r)];
  }
};

// Rewrites a layer's protobuf (what a hostile sender controls).
std::string tamper(const std::string& bytes, const std::function<void(lightstream::v1::LightFrame&)>& f) {
  lightstream::v1::LightFrame m;
  EXPECT_TRUE(m.ParseFromString(bytes));
  f(m);
  return m.SerializeAsString();
}

// Row 11: one layer-0 message with sequence 2^64-1, then valid frames: listen took no valid
// frame again. Now the incomplete absurd frame gives way to the valid stream.
TEST(ReceiverHardening, ALoneAbsurdSequenceDoesNotBlockTheValidStream) {
  Stream s;
  s.feed(s.encode(std::numeric_limits<std::uint64_t>::max(), test::spreadLights(kN)), 0);
  int taken = 0;
  for (std::uint64_t seq = 1; seq <= 20; ++seq) {
    s.feed(s.encode(seq, test::spreadLights(kN)));
    if (auto f = s.rx.take()) {
      EXPECT_EQ(f->meta.sequence, seq);
      ++taken;
    }
  }
  EXPECT_GE(taken, 19);
  EXPECT_GE(s.rejected(RejectReason::kSequenceJump), 1u);
}

// The same absurd number in the middle of a running stream: refused outright (no frame can be
// that far ahead after 50 ms), and the stream goes on without a segment change.
TEST(ReceiverHardening, AnAbsurdSequenceInARunningStreamIsRefused) {
  Stream s;
  for (std::uint64_t seq = 1; seq <= 5; ++seq) {
    s.feed(s.encode(seq, test::spreadLights(kN)));
    ASSERT_TRUE(s.rx.take());
  }
  s.feed(s.encode(std::numeric_limits<std::uint64_t>::max(), test::spreadLights(kN)));
  EXPECT_FALSE(s.rx.take());
  EXPECT_EQ(s.rejected(RejectReason::kSequenceJump), 2u);  // both layers
  s.feed(s.encode(6, test::spreadLights(kN)));
  auto f = s.rx.take();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->meta.sequence, 6u);
  EXPECT_EQ(s.rx.stats().segments, 1u);
  // A real outage: 10 s later the sequence has moved on by 200 frames, which is allowed.
  s.nowNs += 10'000'000'000ull;
  s.feed(s.encode(206, test::spreadLights(kN)));
  ASSERT_TRUE(s.rx.take());
}

// Row 14: decoded lights summing to 886x the frame's total_rgb were accepted.
TEST(ReceiverHardening, LightsExceedingTotalRgbAreRefused) {
  Stream s;
  std::vector<EncodedLayer> layers = s.encode(1, test::spreadLights(kN), LightEncoding::Unequal);
  for (EncodedLayer& l : layers)
    l.bytes = tamper(l.bytes, [](lightstream::v1::LightFrame& m) {
      for (int c = 0; c < m.total_rgb_size(); ++c) m.set_total_rgb(c, m.total_rgb(c) / 886.0f);
    });
  s.feed(layers);
  EXPECT_FALSE(s.rx.take());
  EXPECT_GE(s.rejected(RejectReason::kPowerMismatch), 1u);
  s.feed(s.encode(2, test::spreadLights(kN), LightEncoding::Unequal));
  EXPECT_TRUE(s.rx.take()) << "an honest frame after it is taken";
}

// Row 14: a payload stream id or layer that differs from its topic.
TEST(ReceiverHardening, PayloadStreamAndLayerMustMatchTheTopic) {
  Stream s;
  std::vector<EncodedLayer> layers = s.encode(1, test::spreadLights(kN));
  s.rx.feed(topicForLayer("s", 1), bytesOf(layers[0].bytes), s.nowNs);  // layer 0 on topic 1
  EXPECT_EQ(s.rejected(RejectReason::kWrongLayer), 1u);
  FrameMeta other;
  other.streamId = "t";
  Result<std::vector<EncodedLayer>> t = encodeFrame(test::spreadLights(kN), other);
  ASSERT_TRUE(t.ok());
  s.rx.feed(topicForLayer("s", 0), bytesOf(t.value()[0].bytes), s.nowNs);
  EXPECT_EQ(s.rejected(RejectReason::kWrongStream), 1u);
  EXPECT_FALSE(s.rx.take());
}

// Row 12: `--lights 1` on valid frames near the rgb limits: rescaling overflowed to inf on
// every line. Now such a frame is refused and counted; nothing non-finite is handed out.
TEST(ReceiverHardening, RescalingThatWouldOverflowRefusesTheFrame) {
  // 216 lights (4 layers), all power in blue, the first light carrying almost all of it: the
  // encoder accepts the frame (total below FLT_MAX / 128), but the first light alone rescaled
  // by 216 / 1 is beyond FLT_MAX.
  constexpr std::size_t kBig = 216;
  ReceiverBudget one;
  one.lights = 1;
  Stream s(one, kBig);
  const float total = std::numeric_limits<float>::max() / 130.0f;
  LightSet lights = test::spreadLights(kBig, 0.0f);
  for (glm::vec3& c : lights.rgb) c = glm::vec3(0.0f, 0.0f, total * 0.05f / kBig);
  lights.rgb[0] = glm::vec3(0.0f, 0.0f, total * 0.9f);
  std::vector<EncodedLayer> layers = s.encode(1, lights, LightEncoding::Unequal);
  ASSERT_FALSE(layers.empty());
  s.feed(layers);
  std::optional<ReceivedFrame> f = s.rx.take();
  if (f) {
    for (const glm::vec3& c : f->lights.rgb)
      EXPECT_TRUE(std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z));
  }
  EXPECT_FALSE(f) << "0.9 x FLT_MAX / 130 x 216 overflows: the frame must be refused";
  EXPECT_EQ(s.rejected(RejectReason::kNotFinite), 1u) << s.rx.stats().describeRejections();
  EXPECT_NE(s.rx.stats().describeRejections().find("not finite"), std::string::npos);
  s.feed(s.encode(2, test::spreadLights(kBig)));
  EXPECT_TRUE(s.rx.take());
}

}  // namespace
}  // namespace ls::wire
