#pragma once
// Subscriber: a SUB socket connected to a Publisher or a Relay.
//
// ZeroMQ reconnects by itself: the reconnect interval starts at reconnectIntervalMs and
// backs off to reconnectIntervalMaxMs, so a restarted server is picked up within about a
// second, and the subscriptions are sent again on every new connection. Prefix filtering
// happens at the sender over tcp/ipc/inproc, so an unsubscribed layer costs no bandwidth.
// A silent server is detected by silentFor(): time since the last message of any kind
// (the server sends heartbeats when idle). Not thread-safe: one thread uses a Subscriber.
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ls/core/result.h"
#include "ls/net/context.h"
#include "ls/net/curve.h"
#include "ls/net/publisher.h"
#include "ls/wire/frame.h"

namespace ls::net {

/// The largest message frame a Subscriber (or a Relay's upstream side) accepts: the decoder's
/// own limit (wire::kMaxMessageBytes). A longer frame disconnects the sender (it reconnects).
inline constexpr std::int64_t kMaxInboundMessageBytes =
    static_cast<std::int64_t>(wire::kMaxMessageBytes);

struct SubscriberOptions {
  int receiveHighWaterMark = 1000;  ///< messages queued here before the sender drops
  int reconnectIntervalMs = 100;
  int reconnectIntervalMaxMs = 1000;
  double rateWindowSeconds = 1.0;   ///< window of the moving bytes/s estimate
  int handshakeTimeoutMs = 3000;    ///< ZMQ_HANDSHAKE_IVL
  std::optional<CurveClientOptions> curve;  ///< unset: no security (NULL mechanism)
};

struct Message {
  std::string topic;
  std::vector<std::uint8_t> payload;
};

class Subscriber {
 public:
  using Clock = std::chrono::steady_clock;

  /// Connects to `endpoint` (the connection itself is made in the background). `context` must
  /// outlive the Subscriber.
  static Result<std::unique_ptr<Subscriber>> connect(Context& context,
                                                     const std::string& endpoint,
                                                     SubscriberOptions options = {});
  ~Subscriber();
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  /// Subscribes to every topic that starts with `prefix` ("" = everything).
  Status subscribe(std::string_view prefix);
  Status unsubscribe(std::string_view prefix);

  /// The next message, waiting up to `timeout`; nullopt on timeout. Messages that are not
  /// exactly two frames are skipped and counted (malformed()).
  std::optional<Message> receive(std::chrono::milliseconds timeout);

  /// Bytes (topic + payload) and messages received on topics starting with `prefix`.
  TopicCounters received(std::string_view prefix = "") const;
  const std::map<std::string, TopicCounters, std::less<>>& receivedPerTopic() const;
  /// Moving estimate of received bytes per second over the last rateWindowSeconds.
  double bytesPerSecond() const;
  /// Time since the last message of any kind (since connect() before the first one).
  Clock::duration silentFor() const;
  std::uint64_t malformed() const;

 private:
  struct Impl;
  explicit Subscriber(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::net
