#include "ls/net/relay.h"

#include "ls/net/endpoint.h"

#include <string_view>

#include <zmq.hpp>

#include "ls/net/publisher.h"
#include "ls/net/subscriber.h"
#include "ls/wire/topic.h"

#include "context_impl.h"
#include "prefix_counts.h"
#include "zap.h"

namespace ls::net {

struct Relay::Impl {
  std::unique_ptr<detail::CurveServerBinding> curve;  // outlives the sockets
  zmq::socket_t upstream;    // XSUB, connected
  zmq::socket_t downstream;  // XPUB, bound
  zmq::socket_t control;     // PAIR, the loop's end of the stop signal
  zmq::socket_t stopper;     // PAIR, stop()'s end
  std::string endpoint;
  std::thread thread;
  std::atomic<std::uint64_t> messagesDown{0};
  std::atomic<std::uint64_t> bytesDown{0};
  std::atomic<std::uint64_t> subscriptionsUp{0};
  std::atomic<std::uint64_t> subscriptionsRefused{0};
  std::size_t maxSubscriptions = 0;
  detail::PrefixCounts admitted;  // distinct prefixes subscribed downstream
  bool stopped = false;
  // Why the loop ended: written by the loop thread before `ended` is set (release), read after
  // (acquire).
  std::atomic<bool> ended{false};
  Status endStatus;

  // One message from downstream: a subscription (1 + prefix) or an unsubscription (0 + prefix).
  // Admitted ones take effect downstream (manual mode: for the peer that sent it) and travel
  // upstream; anything else is dropped and counted.
  void fromDownstream() {
    zmq::message_t msg;
    if (!downstream.recv(msg, zmq::recv_flags::dontwait)) return;
    if (msg.more()) {  // not a subscription: discard the rest of it
      while (msg.more() && downstream.recv(msg, zmq::recv_flags::dontwait)) {
      }
      ++subscriptionsRefused;
      return;
    }
    const auto* data = static_cast<const char*>(msg.data());
    if (msg.size() == 0 || (data[0] != 0 && data[0] != 1)) {
      ++subscriptionsRefused;
      return;
    }
    const std::string_view prefix(data + 1, msg.size() - 1);
    if (data[0] == 0) {
      downstream.set(zmq::sockopt::unsubscribe, prefix);
      admitted.release(prefix);
    } else {
      if (!wire::subscriptionCanMatchAny(prefix) || !admitted.admit(prefix, maxSubscriptions)) {
        ++subscriptionsRefused;
        return;
      }
      downstream.set(zmq::sockopt::subscribe, prefix);
    }
    (void)upstream.send(msg, zmq::send_flags::dontwait);
    ++subscriptionsUp;
  }

  // Moves one whole multipart message from `from` to `to`; returns its bytes.
  static std::uint64_t forward(zmq::socket_t& from, zmq::socket_t& to) {
    std::uint64_t bytes = 0;
    for (;;) {
      zmq::message_t part;
      if (!from.recv(part, zmq::recv_flags::dontwait)) return bytes;
      bytes += part.size();
      const bool more = part.more();
      (void)to.send(part, more ? zmq::send_flags::sndmore : zmq::send_flags::none);
      if (!more) return bytes;
    }
  }

  void run() {
    try {
      for (;;) {
        zmq::pollitem_t items[] = {{upstream.handle(), 0, ZMQ_POLLIN, 0},
                                   {downstream.handle(), 0, ZMQ_POLLIN, 0},
                                   {control.handle(), 0, ZMQ_POLLIN, 0}};
        zmq::poll(items, 3, std::chrono::milliseconds(-1));
        if (items[2].revents & ZMQ_POLLIN) break;
        if (items[0].revents & ZMQ_POLLIN) {
          bytesDown += forward(upstream, downstream);
          ++messagesDown;
        }
        if (items[1].revents & ZMQ_POLLIN) fromDownstream();
      }
      endStatus = Status();
    } catch (const zmq::error_t& e) {
      // The context is closing, or a socket failed: say which, and stop.
      endStatus = makeError(e.num() == ETERM ? ErrorCode::kUnavailable : ErrorCode::kNetwork,
                            std::string("relay thread stopped: ") + e.what() +
                                (e.num() == ETERM ? " (the context was closed)" : ""));
    } catch (const std::exception& e) {
      endStatus = makeError(ErrorCode::kInternal, std::string("relay thread stopped: ") + e.what());
    }
    ended.store(true, std::memory_order_release);
    upstream.close();
    downstream.close();
    control.close();
  }
};

Result<std::unique_ptr<Relay>> Relay::start(Context& context,
                                            const std::string& upstreamGiven,
                                            const std::string& downstreamGiven,
                                            RelayOptions options) {
  Result<std::string> up = normaliseEndpoint(upstreamGiven, EndpointUse::kConnect);
  if (!up) return up.status();
  Result<std::string> down = normaliseEndpoint(downstreamGiven, EndpointUse::kBind);
  if (!down) return down.status();
  const std::string& upstreamEndpoint = up.value();
  const std::string& downstreamBind = down.value();
  static std::atomic<std::uint64_t> relayCount{0};
  auto impl = std::make_unique<Impl>();
  const std::string controlEndpoint = "inproc://ls-relay-control-" + std::to_string(relayCount++);
  try {
    impl->upstream = zmq::socket_t(context.impl().zmq, zmq::socket_type::xsub);
    impl->upstream.set(zmq::sockopt::linger, 0);
    impl->upstream.set(zmq::sockopt::rcvhwm, options.highWaterMark);
    impl->upstream.set(zmq::sockopt::sndhwm, options.highWaterMark);
    impl->upstream.set(zmq::sockopt::reconnect_ivl, options.reconnectIntervalMs);
    impl->upstream.set(zmq::sockopt::reconnect_ivl_max, options.reconnectIntervalMaxMs);
    impl->upstream.set(zmq::sockopt::maxmsgsize, kMaxInboundMessageBytes);
    impl->upstream.set(zmq::sockopt::handshake_ivl, options.handshakeTimeoutMs);
    if (options.upstreamCurve) {
      if (Status s = detail::configureCurveClient(impl->upstream, *options.upstreamCurve); !s)
        return Error{upstreamEndpoint + ": " + s.error()};
    }
    impl->upstream.connect(upstreamEndpoint);

    impl->downstream = zmq::socket_t(context.impl().zmq, zmq::socket_type::xpub);
    impl->downstream.set(zmq::sockopt::linger, 0);
    impl->downstream.set(zmq::sockopt::sndhwm, options.highWaterMark);
    impl->downstream.set(zmq::sockopt::rcvhwm, kSubscriptionQueuePerPeer);  // see publisher.cpp
    impl->downstream.set(zmq::sockopt::xpub_verbose, 1);
    impl->downstream.set(zmq::sockopt::xpub_manual, 1);
    impl->downstream.set(zmq::sockopt::maxmsgsize, kMaxInboundSubscriptionBytes);
    impl->downstream.set(zmq::sockopt::handshake_ivl, options.handshakeTimeoutMs);
    if (options.downstreamCurve) {
      auto binding =
          detail::configureCurveServer(context.impl(), impl->downstream, *options.downstreamCurve);
      if (!binding) return Error{downstreamBind + ": " + binding.error()};
      impl->curve = std::move(binding.value());
    }
    impl->downstream.bind(downstreamBind);
    impl->endpoint = impl->downstream.get(zmq::sockopt::last_endpoint);

    impl->control = zmq::socket_t(context.impl().zmq, zmq::socket_type::pair);
    impl->control.bind(controlEndpoint);
    impl->stopper = zmq::socket_t(context.impl().zmq, zmq::socket_type::pair);
    impl->stopper.set(zmq::sockopt::linger, 0);
    impl->stopper.connect(controlEndpoint);
  } catch (const zmq::error_t& e) {
    return makeError(ErrorCode::kNetwork,
                     "relay " + upstreamEndpoint + " -> " + downstreamBind + ": " + detail::bindHint(e));
  }
  // The three loop sockets move to the thread (thread creation is a full memory barrier).
  impl->maxSubscriptions = options.maxSubscriptions;
  impl->thread = std::thread([raw = impl.get()] { raw->run(); });
  return std::unique_ptr<Relay>(new Relay(std::move(impl)));
}

Relay::Relay(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Relay::~Relay() { stop(); }

const std::string& Relay::endpoint() const { return impl_->endpoint; }

void Relay::stop() {
  if (impl_->stopped) return;
  impl_->stopped = true;
  try {
    (void)impl_->stopper.send(zmq::str_buffer("stop"), zmq::send_flags::none);
  } catch (const zmq::error_t&) {
    // Cannot fail on a connected inproc PAIR short of the context closing.
  }
  if (impl_->thread.joinable()) impl_->thread.join();
  impl_->stopper.close();
}

bool Relay::running() const { return !impl_->ended.load(std::memory_order_acquire); }

Status Relay::endStatus() const {
  if (running()) return Status();
  return impl_->endStatus;
}

RelayStats Relay::stats() const {
  RelayStats s;
  s.messagesDown = impl_->messagesDown.load();
  s.bytesDown = impl_->bytesDown.load();
  s.subscriptionsUp = impl_->subscriptionsUp.load();
  s.subscriptionsRefused = impl_->subscriptionsRefused.load();
  if (impl_->curve) {
    s.authRefused = impl_->curve->domain->refused.load();
    s.authAdmitted = impl_->curve->domain->admitted.load();
  }
  return s;
}

}  // namespace ls::net
