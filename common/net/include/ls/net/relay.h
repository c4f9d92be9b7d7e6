#pragma once
// Relay: an XSUB socket connected upstream and an XPUB socket bound downstream, forwarded by
// a poll loop on its own thread. Subscriptions travel upstream (every downstream subscription
// reaches the publisher and triggers its last-value cache), so a layer no downstream node
// subscribes to never crosses the upstream link either. Stopping is clean: stop() (or the
// destructor) signals the loop through an inproc PAIR socket and joins.
// Bounded against any downstream peer: ZMQ_MAXMSGSIZE admits nothing longer than a
// subscription to the longest topic (a 1 MiB "subscription" disconnects its sender instead of
// entering libzmq's subscription trie, whose recursive removal overflowed the stack); in
// ZMQ_XPUB_MANUAL mode only subscriptions that can match a lightstream topic are admitted, at
// most maxSubscriptions distinct prefixes; the handshake must finish in handshakeTimeoutMs.
// Upstream, frames longer than the decoder's limit disconnect the sender.
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <cstddef>
#include <string>
#include <thread>

#include "ls/core/result.h"
#include "ls/net/context.h"
#include "ls/net/curve.h"

namespace ls::net {

struct RelayOptions {
  int highWaterMark = 1000;  ///< per pipe, both sides
  int reconnectIntervalMs = 100;
  int reconnectIntervalMaxMs = 1000;
  int handshakeTimeoutMs = 3000;  ///< ZMQ_HANDSHAKE_IVL, both sides
  std::size_t maxSubscriptions = 4096;  ///< distinct prefixes admitted from downstream
  std::optional<CurveClientOptions> upstreamCurve;    ///< as a client of the upstream server
  std::optional<CurveServerOptions> downstreamCurve;  ///< as a server to downstream nodes
};

struct RelayStats {
  std::uint64_t messagesDown = 0;   ///< messages forwarded downstream (multipart = 1)
  std::uint64_t bytesDown = 0;      ///< their bytes (all frames): the upstream link's load
  std::uint64_t subscriptionsUp = 0;  ///< (un)subscribe messages forwarded upstream
  std::uint64_t subscriptionsRefused = 0;  ///< not a lightstream prefix, or over the cap
  std::uint64_t authRefused = 0;
  std::uint64_t authAdmitted = 0;
};

class Relay {
 public:
  /// Connects `upstream`, binds `downstreamBind` and starts forwarding. `context` must outlive
  /// the Relay (both sockets and the stop signal are made from it).
  static Result<std::unique_ptr<Relay>> start(Context& context, const std::string& upstream,
                                              const std::string& downstreamBind,
                                              RelayOptions options = {});
  ~Relay();
  Relay(const Relay&) = delete;
  Relay& operator=(const Relay&) = delete;

  /// The bound downstream endpoint (ZMQ_LAST_ENDPOINT).
  const std::string& endpoint() const;
  /// Stops the forwarding thread and closes both sockets; idempotent.
  void stop();
  RelayStats stats() const;
  /// False once the forwarding thread has ended: after stop(), or on its own when a socket
  /// failed. Callers poll it so that a relay that stopped forwarding does not look alive.
  bool running() const;
  /// Why the thread ended: ok after stop(), an error with its reason otherwise (ok while
  /// running).
  Status endStatus() const;

 private:
  struct Impl;
  explicit Relay(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ls::net
