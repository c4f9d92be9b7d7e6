#pragma once
// Publisher: an XPUB socket bound to one endpoint (tcp://, ipc://, inproc://).
//
// - publish() never blocks: a subscriber whose queue is full (SNDHWM on our side, RCVHWM and
//   the TCP buffers on its side) silently loses that message while every other subscriber
//   still gets it. That is what keeps a slow or stopped subscriber from slowing the publisher
//   or the others; the subscriber sees the loss as a gap in the sequence numbers of the
//   payloads. The publisher cannot see per-subscriber drops (libzmq does not report them);
//   `dropped` counts only messages that could not be queued at all.
// - Last-value cache: the newest payload of each sticky topic (info and layers, see
//   isSticky) is kept; when a subscription arrives whose prefix covers a sticky topic, that
//   topic's last value is sent again. ZMQ_XPUB_VERBOSE makes every subscription visible,
//   also a repeated prefix. The re-send goes to ALL subscribers of that topic (PUB cannot
//   address one), so subscribers de-duplicate by the sequence number inside the payload.
// - Subscriptions are read in the caller's thread, in publish(), heartbeat() and pump(): a
//   caller that publishes once per frame serves a late joiner within one frame period; an
//   idle caller calls pump(wait) or heartbeat() to stay prompt.
// Not thread-safe: one thread uses a Publisher.
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "ls/core/result.h"
#include "ls/net/context.h"
#include "ls/net/curve.h"
#include "ls/wire/sink.h"

namespace ls::net {

struct PublisherOptions {
  std::string stream = "default";  ///< stream id: heartbeat() sends on heartbeatTopic(stream)
  int sendHighWaterMark = 1000;    ///< messages queued per subscriber before it drops
  std::optional<CurveServerOptions> curve;  ///< unset: no security (NULL mechanism)
};

/// Counters of one topic (or the sum over a prefix).
struct TopicCounters {
  std::uint64_t messages = 0;
  std::uint64_t bytes = 0;  ///< topic + payload bytes
};

/// Sum of the counters of every topic that starts with `prefix` ("" sums them all).
TopicCounters sumWithPrefix(const std::map<std::string, TopicCounters, std::less<>>& perTopic,
                            std::string_view prefix);

struct PublisherStats {
  std::uint64_t messages = 0;       ///< publish() + heartbeat() calls that were queued
  std::uint64_t bytes = 0;          ///< their topic + payload bytes
  std::uint64_t dropped = 0;        ///< messages that could not be queued at all
  std::uint64_t subscriptions = 0;  ///< subscribe messages seen (verbose: every one)
  std::uint64_t unsubscriptions = 0;
  std::uint64_t cacheResends = 0;   ///< last values re-sent to late joiners
  std::uint64_t authRefused = 0;    ///< CURVE clients refused by the ZAP allowlist
  std::uint64_t authAdmitted = 0;   ///< CURVE clients admitted
};

class Publisher final : public wire::MessageSink {
 public:
  /// Binds `endpoint` ("tcp://127.0.0.1:*" picks a free port: read endpoint()). `context`
  /// must outlive the Publisher.
  static Result<std::unique_ptr<Publisher>> bind(Context& context, const std::string& endpoint,
                                                 PublisherOptions options = {});
  ~Publisher() override;
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  /// The bound endpoint with the real port (ZMQ_LAST_ENDPOINT), e.g. "tcp://0.0.0.0:41234".
  const std::string& endpoint() const;

  /// Sends [topic, payload]; false if it could not be queued (counted as dropped). Never
  /// blocks. A sticky topic's payload becomes its last value.
  bool publish(std::string_view topic, std::span<const std::uint8_t> payload);
  bool publish(std::string_view topic, std::string_view payload);
  /// MessageSink: publish(topic, payload); the log time is not sent (payloads carry theirs).
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t logTimeNs) override;
  /// Forgets the last values of the sticky topics starting with `prefix` (e.g. when a stream
  /// now has fewer layers, so a late joiner is not sent an older frame's extra layers).
  void forgetLastValues(std::string_view prefix);
  /// Sends `payload` on heartbeatTopic(stream) (not sticky). The caller calls it, e.g. once
  /// per frame period while no frame is sent, so subscribers can tell a silent server.
  bool heartbeat(std::span<const std::uint8_t> payload = {});

  /// Serves pending subscriptions, waiting up to `wait` for the first; returns how many
  /// subscription messages were handled.
  int pump(std::chrono::milliseconds wait = std::chrono::milliseconds(0));

  PublisherStats stats() const;
  /// Sent counters summed over every topic that starts with `prefix`.
  TopicCounters sent(std::string_view prefix) const;
  /// Sent counters per topic.
  const std::map<std::string, TopicCounters, std::less<>>& sentPerTopic() const;

 private:
  struct Impl;
  explicit Publisher(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::net
