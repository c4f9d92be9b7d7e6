// The environment image through FrameReceiver (options.backdrop): its topic subscribed only when
// asked, each image checked before use (sizes bounded before decompression, exact decompressed
// size, finite values), refusals counted with the backdrop's own reasons, the newest kept.
#include <gtest/gtest.h>

#include "lightstream/v1/lightstream.pb.h"
#include "ls/wire/environment.h"
#include "ls/wire/frame_receiver.h"
#include "ls/wire/topic.h"

namespace ls::wire {
namespace {

namespace pb = lightstream::v1;

std::span<const std::uint8_t> bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

std::string image(std::uint64_t sequence, int w = 4, int h = 2) {
  EnvironmentImageData e;
  e.streamId = "s";
  e.sequence = sequence;
  e.width = w;
  e.height = h;
  e.rgb.assign(3 * static_cast<std::size_t>(w) * h, 0.5f);
  Result<std::string> m = encodeEnvironmentImage(e);
  EXPECT_TRUE(m.ok());
  return m.ok() ? m.value() : std::string();
}

// The valid image with one change made to its message.
template <class F>
std::string tampered(F change) {
  pb::EnvironmentImage msg;
  EXPECT_TRUE(msg.ParseFromString(image(7)));
  change(msg);
  return msg.SerializeAsString();
}

std::uint64_t count(const FrameReceiver& r, RejectReason why) {
  return r.stats().rejected[static_cast<std::size_t>(why)];
}

FrameReceiverOptions withBackdrop() {
  FrameReceiverOptions o;
  o.stream = "s";
  o.backdrop = true;
  return o;
}

TEST(EnvironmentReceiver, TopicOnlyWhenAsked) {
  FrameReceiverOptions o;
  o.stream = "s";
  FrameReceiver plain(o);
  const std::string topic = topicForBackdrop("s");
  EXPECT_EQ(std::count(plain.topics().begin(), plain.topics().end(), topic), 0);
  plain.feed(topic, bytes(image(1)), 0);
  EXPECT_FALSE(plain.backdrop());
  EXPECT_EQ(plain.stats().rejectedTotal(), 0u);
  FrameReceiver asked(withBackdrop());
  EXPECT_EQ(std::count(asked.topics().begin(), asked.topics().end(), topic), 1);
  // And after StreamInfo chose the lists (the topics are rebuilt).
  StreamInfoData info;
  info.streamId = "s";
  info.lightCount = 72;
  info.layerBoundaries = layerBoundaries(72);
  info.fps = 10;
  asked.feed(topicForInfo("s"), bytes(encodeStreamInfo(info)), 0);
  EXPECT_GT(asked.layers(), 0);
  EXPECT_EQ(std::count(asked.topics().begin(), asked.topics().end(), topic), 1);
}

TEST(EnvironmentReceiver, TakesTheNewestAndRefusesOlder) {
  FrameReceiver r(withBackdrop());
  const std::string topic = topicForBackdrop("s");
  r.feed(topic, bytes(image(5)), 0);
  ASSERT_TRUE(r.backdrop());
  EXPECT_EQ(r.backdrop()->width, 4);
  std::optional<EnvironmentImageData> got = r.takeBackdrop();
  ASSERT_TRUE(got);
  EXPECT_NEAR(got->rgb[0], 0.5f, 0.5f / 511);
  EXPECT_FALSE(r.takeBackdrop());  // handed out once
  r.feed(topic, bytes(image(5)), 1);  // the sticky re-send: no new image, no refusal
  EXPECT_FALSE(r.takeBackdrop());
  r.feed(topic, bytes(image(3)), 2);
  EXPECT_EQ(count(r, RejectReason::kBackdropStale), 1u);
  r.feed(topic, bytes(image(6)), 3);
  ASSERT_TRUE(r.takeBackdrop());
  EXPECT_EQ(r.stats().backdrops, 2u);
  EXPECT_GT(r.stats().backdropBytes, 0u);
  EXPECT_EQ(r.bytesPerSecond(), 0.0);  // not light: outside the byte-rate budget
}

TEST(EnvironmentReceiver, RefusesWhatItCannotBound) {
  FrameReceiver r(withBackdrop());
  const std::string topic = topicForBackdrop("s");
  const auto feed = [&](const std::string& m) { r.feed(topic, bytes(m), 0); };
  // Over 16 KB before anything is parsed.
  feed(tampered([](pb::EnvironmentImage& m) { m.set_data(std::string(17000, 'x')); }));
  EXPECT_EQ(count(r, RejectReason::kBackdropOversize), 1u);
  // width x height beyond the bound (a small message claiming a huge image).
  feed(tampered([](pb::EnvironmentImage& m) {
    m.set_width(4096);
    m.set_height(4096);
  }));
  EXPECT_EQ(count(r, RejectReason::kBackdropOversize), 2u);
  // The zstd frame declares 4 x 2 x 4 bytes, the message 8 x 2: refused before decompressing.
  feed(tampered([](pb::EnvironmentImage& m) { m.set_width(8); }));
  EXPECT_EQ(count(r, RejectReason::kBackdropCorrupt), 1u);
  feed(tampered([](pb::EnvironmentImage& m) { m.set_data("not zstd"); }));
  EXPECT_EQ(count(r, RejectReason::kBackdropCorrupt), 2u);
  feed(tampered([](pb::EnvironmentImage& m) { m.mutable_data()->append("tail"); }));
  EXPECT_EQ(count(r, RejectReason::kBackdropCorrupt), 3u);
  // A scale that would overflow a float.
  feed(tampered([](pb::EnvironmentImage& m) { m.set_scale_log2(200); }));
  EXPECT_EQ(count(r, RejectReason::kBackdropNotFinite), 1u);
  feed(tampered([](pb::EnvironmentImage& m) {
    m.set_encoding(static_cast<pb::EnvironmentEncoding>(9));
  }));
  feed("\xff\xff\xff");
  EXPECT_EQ(count(r, RejectReason::kBackdropMalformed), 2u);
  feed(tampered([](pb::EnvironmentImage& m) { m.set_schema_major(2); }));
  EXPECT_EQ(count(r, RejectReason::kOtherMajor), 1u);
  feed(tampered([](pb::EnvironmentImage& m) { m.set_stream_id("other"); }));
  EXPECT_EQ(count(r, RejectReason::kWrongStream), 1u);
  EXPECT_FALSE(r.backdrop());
  EXPECT_NE(r.stats().describeRejections().find("backdrop too large"), std::string::npos);
  // After all that, a valid image is still taken.
  feed(image(9));
  EXPECT_TRUE(r.backdrop());
}

}  // namespace
}  // namespace ls::wire
