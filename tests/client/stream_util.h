#pragma once
// A light stream made by the test itself, for the client's stream tests: a net::Publisher on
// tcp://127.0.0.1:* and a wire::StreamWriter (the server's own writer) publishing the light
// list a function gives for each frame at a fixed rate, on a thread of its own. A second
// function may publish anything else after each frame (junk, for the robustness tests), so a
// test knows exactly what the client was sent.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "ls/core/light_set.h"
#include "ls/net/context.h"
#include "ls/net/publisher.h"
#include "ls/wire/frame.h"
#include "ls/wire/stream_writer.h"

namespace ls::test {

class FakeStream {
 public:
  using LightsFor = std::function<LightSet(std::uint64_t frame)>;
  using Extra = std::function<void(net::Publisher&, std::uint64_t frame)>;

  explicit FakeStream(LightsFor lights, Extra extra = {}, double fps = 20.0,
                      const std::string& bind = "tcp://127.0.0.1:*")
      : lights_(std::move(lights)), extra_(std::move(extra)), fps_(fps) {
    Result<std::unique_ptr<net::Publisher>> bound = net::Publisher::bind(context_, bind);
    EXPECT_TRUE(bound.ok()) << (bound.ok() ? "" : bound.error());
    if (!bound) return;
    publisher_ = std::move(bound.value());
    endpoint_ = publisher_->endpoint();
    thread_ = std::thread([this] { loop(); });
  }
  ~FakeStream() { stop(); }
  FakeStream(const FakeStream&) = delete;
  FakeStream& operator=(const FakeStream&) = delete;

  /// "tcp://127.0.0.1:PORT".
  const std::string& endpoint() const { return endpoint_; }
  std::uint64_t frames() const { return frames_.load(); }
  /// Ends the stream (the publisher closes: the server vanishes).
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    publisher_.reset();
  }

 private:
  void loop() {
    wire::StreamWriterOptions wo;
    wo.info.source = "test:fake-stream";
    wo.info.fps = static_cast<float>(fps_);
    wo.info.filter = "none";
    wire::StreamWriter writer(*publisher_, wo);
    const auto period = std::chrono::duration_cast<std::chrono::milliseconds>(
        std::chrono::duration<double>(1.0 / fps_));
    for (std::uint64_t k = 0; !stop_.load(); ++k) {
      const Status st = writer.writeFrame(lights_(k), wire::monotonicNowNs());
      EXPECT_TRUE(st.ok()) << (st.ok() ? "" : st.error());
      if (extra_) extra_(*publisher_, k);
      frames_.store(k + 1);
      publisher_->pump(period);
    }
  }

  net::Context context_;
  std::unique_ptr<net::Publisher> publisher_;
  std::string endpoint_;
  LightsFor lights_;
  Extra extra_;
  double fps_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> frames_{0};
  std::thread thread_;
};

/// The lights a subscriber decodes from `lights` (the wire quantises them): every layer of one
/// encoded frame, decoded and concatenated (not rescaled).
inline LightSet throughTheWire(const LightSet& lights) {
  LightSet out;
  Result<std::vector<wire::EncodedLayer>> layers = wire::encodeFrame(lights, wire::FrameMeta{});
  EXPECT_TRUE(layers.ok()) << (layers.ok() ? "" : layers.error());
  if (!layers) return out;
  for (const wire::EncodedLayer& l : layers.value()) {
    Result<wire::DecodedLayer> d = wire::decodeLayer(std::string_view(l.bytes));
    EXPECT_TRUE(d.ok()) << (d.ok() ? "" : d.error());
    if (!d) return LightSet{};
    for (std::size_t i = 0; i < d->lights.size(); ++i) out.push(d->lights.direction[i], d->lights.rgb[i]);
  }
  return out;
}

}  // namespace ls::test
