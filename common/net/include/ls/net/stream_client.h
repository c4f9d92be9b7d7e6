#pragma once
// StreamClient: what a render node needs from a light stream. It gets StreamInfo first (the
// publisher's last-value cache answers at once), chooses its layers by a light budget, a
// layer count or a byte rate, assembles each frame from its layers and keeps only the newest
// complete frame (a mailbox: a slow node never works through a backlog). It detects gaps by
// sequence number and a silent server by the absence of heartbeats, and a restarted server is
// picked up by ZeroMQ's reconnection (the sequence going backwards resets the assembler).
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "ls/core/light_set.h"
#include "ls/core/result.h"
#include "ls/net/subscriber.h"
#include "ls/wire/assembler.h"
#include "ls/wire/frame.h"

namespace ls::net {

/// How much of the stream to take. The first that is set wins: lights, layers, bytes/s; none
/// set takes every layer.
struct StreamBudget {
  std::size_t lights = 0;        ///< exactly the first `lights` lights (rescaled)
  int layers = 0;                ///< layers 0 .. layers-1
  /// The most layers whose estimated rate fits; then adapted to the measured rate (a layer
  /// dropped when more arrives than the budget, added back when there is room).
  double bytesPerSecond = 0.0;
};

struct StreamClientOptions {
  std::string stream = "default";
  StreamBudget budget;
  SubscriberOptions subscriber;
  /// No message (frames or heartbeats) for this long: the server is silent.
  std::chrono::milliseconds silence{1000};
};

/// One frame as the node uses it.
struct ClientFrame {
  wire::FrameMeta meta;          ///< sequence, capture / publish times, filter, fps
  std::size_t lightCount = 0;    ///< N of the whole frame
  int layers = 0;                ///< layers used
  float estimatedError = 0.0f;   ///< the server's estimate for this prefix (diffuse)
  LightSet lights;               ///< the first n lights, rescaled by N / n
};

class StreamClient {
 public:
  static Result<std::unique_ptr<StreamClient>> connect(const std::string& endpoint,
                                                       const StreamClientOptions& options);
  ~StreamClient();

  /// Reads everything that has arrived (waiting up to `wait` for the first message) and returns
  /// the newest complete frame newer than the last one returned, or nothing.
  std::optional<ClientFrame> poll(std::chrono::milliseconds wait);

  const std::optional<wire::StreamInfoData>& info() const;
  /// Layers subscribed to (0 before StreamInfo).
  int layers() const;
  /// Frames the server published that this client never returned (sequence gaps, including
  /// frames replaced in the mailbox before poll() saw them).
  std::uint64_t missedFrames() const;
  /// True when nothing arrived for options.silence.
  bool serverSilent() const;
  const Subscriber& subscriber() const;

  /// Estimated bytes per second of layers 0..k-1 of a stream (payload + topics).
  static double estimateBytesPerSecond(const wire::StreamInfoData& info, int layers);

 private:
  struct Impl;
  explicit StreamClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::net
