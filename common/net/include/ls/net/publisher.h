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
//   topic's last value is sent again. The re-send goes to ALL subscribers of that topic
//   (stable libzmq cannot address one peer: ZMQ_XPUB_MANUAL_LAST_VALUE is a draft option of
//   4.3.4), so it is rate-limited per topic: at most one re-send per cacheResendInterval;
//   subscriptions inside the interval are served by one re-send at its end (or by the next
//   publish of the topic, which reaches the new peer anyway). A late joiner waits at most the
//   interval; a subscription flood costs each subscriber at most one extra copy per topic per
//   interval. Subscribers de-duplicate by the sequence number inside the payload.
// - Bounded by construction (hostile or broken peers): ZMQ_MAXMSGSIZE refuses any inbound
//   message longer than a subscription to the longest topic (libzmq drops that peer before
//   buffering it); in ZMQ_XPUB_MANUAL mode only subscriptions that can match a topic are
//   admitted: every one for this stream (wire::subscriptionCanMatch: a few hundred distinct
//   prefixes), at most maxOtherSubscriptions distinct ones for other streams, so the
//   subscription set is bounded in total and per peer, and a flood of junk cannot lock out
//   this stream's subscribers; the ZMTP handshake must finish within handshakeTimeoutMs.
// - Subscriptions are read in the caller's thread, in publish(), heartbeat() and pump(), for
//   at most subscriptionBudget per publish()/heartbeat() call (a flood never delays a frame by
//   more than that) and for the whole wait in pump(wait): a caller that publishes once per
//   frame serves a late joiner within one frame period; an idle caller calls pump(wait).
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
#include "ls/wire/topic.h"

namespace ls::net {

struct PublisherOptions {
  std::string stream = "default";  ///< stream id: heartbeat() sends on heartbeatTopic(stream)
  int sendHighWaterMark = 1000;    ///< messages queued per subscriber before it drops
  std::optional<CurveServerOptions> curve;  ///< unset: no security (NULL mechanism)
  int handshakeTimeoutMs = 3000;   ///< ZMQ_HANDSHAKE_IVL: a peer silent this long is dropped
  /// Time spent on pending subscriptions per publish() / heartbeat() call.
  std::chrono::microseconds subscriptionBudget{1000};
  /// At most one last-value re-send per sticky topic per interval.
  std::chrono::milliseconds cacheResendInterval{200};
  /// Distinct subscription prefixes admitted for streams other than `stream` (this stream's
  /// own, a few hundred possible ones, are always admitted).
  std::size_t maxOtherSubscriptions = 1024;
};

/// The largest frame a Publisher (or a Relay's downstream side) accepts from a peer. Peers
/// send only subscriptions (at most 1 + wire::kMaxTopicBytes that can match anything) and the
/// handshake, whose largest command is CURVE's INITIATE (about 300 bytes with its metadata); a
/// kibibyte holds both with room for CURVE's per-message overhead. A longer frame disconnects
/// the peer before libzmq buffers it; a subscription that fits but cannot match is refused.
inline constexpr std::int64_t kMaxInboundSubscriptionBytes = 1024;
static_assert(kMaxInboundSubscriptionBytes > 1 + static_cast<std::int64_t>(wire::kMaxTopicBytes));

/// Subscriptions queued per peer in libzmq before it stops reading that peer (ZMQ_RCVHWM of the
/// XPUB sides): ample for real clients, which send a few dozen.
inline constexpr int kSubscriptionQueuePerPeer = 100;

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
  std::uint64_t subscriptions = 0;  ///< subscribe messages admitted (every one, also repeats)
  std::uint64_t subscriptionsRefused = 0;  ///< that could never match a topic of the stream
  std::uint64_t unsubscriptions = 0;
  std::uint64_t cacheResends = 0;   ///< last values re-sent to late joiners
  std::uint64_t cacheResendsDeferred = 0;  ///< subscriptions served by a later, shared re-send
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
  /// MessageSink: true if an admitted subscription covers `topic` (counted per
  /// subscribe and cancel; libzmq reports a prefix gone once when its last peer leaves, so a
  /// prefix two peers held can stay counted after both left: the answer errs towards true).
  bool wants(std::string_view topic) const override;
  /// MessageSink: forgetLastValues(topic).
  void forget(std::string_view topic) override { forgetLastValues(topic); }
  /// Forgets the last values of the sticky topics starting with `prefix` (e.g. when a stream
  /// now has fewer layers, so a late joiner is not sent an older frame's extra layers).
  void forgetLastValues(std::string_view prefix);
  /// Sends `payload` on heartbeatTopic(stream) (not sticky). The caller calls it, e.g. once
  /// per frame period while no frame is sent, so subscribers can tell a silent server.
  bool heartbeat(std::span<const std::uint8_t> payload = {});

  /// Serves pending subscriptions for up to `wait` (waiting for them when there are none);
  /// returns how many subscription messages were handled.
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
