#pragma once
// StreamClient: what a render node needs from a light stream = a Subscriber (transport) + a
// wire::FrameReceiver (everything else: StreamInfo, the choice of layers or of one light level
// by a light budget, a layer count, a byte rate or a target error, assembly, the newest-frame mailbox, segments, gaps, rejections). The
// client subscribes to exactly the topics the receiver wants and follows its changes. A silent
// server is detected by the absence of heartbeats; a restarted server is picked up by ZeroMQ's
// reconnection and the receiver's segment logic (new StreamInfo, sequence going back).
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ls/core/light_set.h"
#include "ls/core/result.h"
#include "ls/net/subscriber.h"
#include "ls/wire/frame.h"
#include "ls/wire/frame_receiver.h"

namespace ls::net {

/// How much of the stream to take (wire::ReceiverBudget).
using StreamBudget = wire::ReceiverBudget;

struct StreamClientOptions {
  std::string stream = "default";
  StreamBudget budget;
  SubscriberOptions subscriber;
  /// No message (frames or heartbeats) for this long: the server is silent.
  std::chrono::milliseconds silence{1000};
  /// Subscribe to the environment image too (topicForBackdrop; schema 1.5): backdrop().
  bool backdrop = false;
};

/// One frame as the node uses it.
using ClientFrame = wire::ReceivedFrame;

class StreamClient {
 public:
  /// `context` must outlive the client.
  static Result<std::unique_ptr<StreamClient>> connect(Context& context,
                                                       const std::string& endpoint,
                                                       const StreamClientOptions& options);
  ~StreamClient();

  /// Reads everything that has arrived (waiting up to `wait` for the first message) and returns
  /// the newest complete frame newer than the last one returned, or nothing.
  std::optional<ClientFrame> poll(std::chrono::milliseconds wait);

  const std::optional<wire::StreamInfoData>& info() const;
  /// The transport-free receiver this client feeds (segments, rejections, heartbeats, stats).
  const wire::FrameReceiver& receiver() const;
  /// One line per new segment of the stream (first StreamInfo, restart, new light count), once.
  std::optional<std::string> takeEvent();
  /// Layers subscribed to (0 before StreamInfo and while taking a level).
  int layers() const;
  /// The light level subscribed to (-1: layers, or before StreamInfo).
  int level() const;
  /// Moves to another level at run time, make-before-break: subscribes to the new level's
  /// topic at once, keeps returning frames of the current level until the first complete
  /// frame of the new one arrives, then unsubscribes the old one (no frame is missed for the
  /// change). `why` becomes choiceReason(). False on a stream without levels (or while taking
  /// layers) or for a level it does not have. Asking for the current level cancels a switch.
  bool requestLevel(int level, std::string why);
  /// The level being switched to (-1: none).
  int pendingLevel() const;
  /// Bytes per second received on level k's topic (payload + topic), measured over the last
  /// rate window (options.subscriber.rateWindowSeconds); nullopt until level k has been
  /// subscribed for a whole window (so a level just added or left reads nothing).
  std::optional<double> measuredLevelBytesPerSecond(int level) const;
  /// Bytes per second received on the other topics (StreamInfo, heartbeats, Stats, layers),
  /// over the same window (0 before a whole window).
  double measuredOtherBytesPerSecond() const;
  /// What the budget chose and why, one line ("level 2 (72 cells lights): estimated error
  /// 0.0031 <= target 0.005, the smallest level that reaches it"); empty before StreamInfo.
  const std::string& choiceReason() const;
  /// The server's statistics (the schema's Stats message, about once a second: fps, per-stage
  /// median and p99, drops, refusals): the newest one not handed out before, or nullopt.
  /// wire::describeStats() makes it one line. Read after poll(), which feeds it.
  std::optional<wire::StatsData> takeStats();
  /// The newest environment image not handed out before (options.backdrop), or nullopt; read
  /// after poll(), which feeds it.
  std::optional<wire::EnvironmentImageData> takeBackdrop();
  /// The newest Stats message received (nullopt before the first).
  const std::optional<wire::StatsData>& latestStats() const;
  /// Frames the server published that this client never returned (sequence gaps, including
  /// frames replaced in the mailbox before poll() saw them).
  std::uint64_t missedFrames() const;
  /// True when nothing arrived for options.silence.
  bool serverSilent() const;
  const Subscriber& subscriber() const;

  /// Estimated bytes per second of layers 0..k-1 of a stream (payload + topics).
  static double estimateBytesPerSecond(const wire::StreamInfoData& info, int layers) {
    return wire::FrameReceiver::estimateBytesPerSecond(info, layers);
  }
  /// Estimated bytes per second of level k of a stream (payload + topic).
  static double estimateLevelBytesPerSecond(const wire::StreamInfoData& info, int level) {
    return wire::FrameReceiver::estimateLevelBytesPerSecond(info, level);
  }

 private:
  struct Impl;
  explicit StreamClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::net
