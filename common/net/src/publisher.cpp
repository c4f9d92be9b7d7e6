#include "ls/net/publisher.h"

#include "ls/net/endpoint.h"

#include <algorithm>
#include <limits>

#include <zmq.hpp>

#include "context_impl.h"
#include "prefix_counts.h"
#include "ls/wire/topic.h"
#include "zap.h"

namespace ls::net {

struct Publisher::Impl {
  using Clock = std::chrono::steady_clock;
  struct Cached {
    std::vector<std::uint8_t> payload;
    Clock::time_point lastResend{};  // epoch: never re-sent
    bool pending = false;            // a subscription waits for the next allowed re-send
  };

  PublisherOptions options;
  std::unique_ptr<detail::CurveServerBinding> curve;  // outlives the socket (declared first)
  zmq::socket_t socket;
  std::string endpoint;
  std::string heartbeatTopic;
  PublisherStats stats;
  std::map<std::string, TopicCounters, std::less<>> perTopic;
  std::map<std::string, Cached, std::less<>> lastValue;  // sticky topics
  std::size_t pendingResends = 0;
  detail::PrefixCounts others;  // admitted prefixes of other streams
  detail::PrefixCounts own;     // admitted prefixes of this stream (what wants() answers from)

  // Sends both frames without blocking; false if the message could not be queued.
  bool send(std::string_view topic, std::span<const std::uint8_t> payload) {
    try {
      if (!socket.send(zmq::const_buffer(topic.data(), topic.size()),
                       zmq::send_flags::sndmore | zmq::send_flags::dontwait))
        return false;
      // Once the first frame is queued the second is too (multipart is atomic).
      return socket.send(zmq::const_buffer(payload.data(), payload.size()),
                         zmq::send_flags::dontwait)
          .has_value();
    } catch (const zmq::error_t&) {
      return false;
    }
  }

  bool sendCounted(std::string_view topic, std::span<const std::uint8_t> payload) {
    serve(std::chrono::duration_cast<Clock::duration>(options.subscriptionBudget), false);
    if (!send(topic, payload)) {
      ++stats.dropped;
      return false;
    }
    const std::uint64_t bytes = topic.size() + payload.size();
    ++stats.messages;
    stats.bytes += bytes;
    auto it = perTopic.find(topic);
    if (it == perTopic.end()) it = perTopic.emplace(std::string(topic), TopicCounters{}).first;
    ++it->second.messages;
    it->second.bytes += bytes;
    return true;
  }

  // A last-value re-send of `topic`, now if its interval has passed, else when it has.
  void resend(const std::string& topic, Cached& c, Clock::time_point now) {
    if (now - c.lastResend >= options.cacheResendInterval) {
      c.lastResend = now;
      if (c.pending) {
        c.pending = false;
        --pendingResends;
      }
      if (send(topic, c.payload)) ++stats.cacheResends;
    } else if (!c.pending) {
      c.pending = true;
      ++pendingResends;
      ++stats.cacheResendsDeferred;
    } else {
      ++stats.cacheResendsDeferred;
    }
  }

  void flushDeferred(Clock::time_point now) {
    if (pendingResends == 0) return;
    for (auto& [topic, c] : lastValue)
      if (c.pending && now - c.lastResend >= options.cacheResendInterval) {
        c.lastResend = now;
        c.pending = false;
        --pendingResends;
        if (send(topic, c.payload)) ++stats.cacheResends;
      }
  }

  // One subscription message: byte 1 = subscribe, 0 = unsubscribe, then the prefix. In
  // ZMQ_XPUB_MANUAL mode a subscription takes effect only when we set it (for the peer whose
  // message was read last); an unsubscription too (one made by libzmq for a peer that left
  // has no peer any more, and the setsockopt does nothing).
  void handleSubscription(const zmq::message_t& msg, Clock::time_point now) {
    if (msg.size() == 0) return;
    const auto* data = static_cast<const char*>(msg.data());
    const std::string_view prefix(data + 1, msg.size() - 1);
    if (data[0] == 0) {
      ++stats.unsubscriptions;
      socket.set(zmq::sockopt::unsubscribe, prefix);
      others.release(prefix);
      own.release(prefix);
      return;
    }
    if (data[0] != 1) return;
    // This stream's prefixes always (a bounded set); other streams' (a player, a test) up to
    // maxOtherSubscriptions distinct prefixes.
    if (wire::subscriptionCanMatch(prefix, options.stream)) {
      own.admit(prefix, std::numeric_limits<std::size_t>::max());  // a bounded set by the scheme
    } else if (!(wire::subscriptionCanMatchAny(prefix) &&
                 others.admit(prefix, options.maxOtherSubscriptions))) {
      ++stats.subscriptionsRefused;
      return;
    }
    ++stats.subscriptions;
    socket.set(zmq::sockopt::subscribe, prefix);
    // Last-value cache: re-send every sticky topic this prefix covers (rate-limited).
    for (auto& [topic, c] : lastValue)
      if (std::string_view(topic).starts_with(prefix)) resend(topic, c, now);
  }

  // Reads pending subscription messages for up to `budget`; with `wait`, waits for them within
  // the budget when none are pending.
  int serve(Clock::duration budget, bool wait) {
    int handled = 0;
    const Clock::time_point start = Clock::now();
    const Clock::time_point deadline = start + budget;
    try {
      flushDeferred(start);
      zmq::message_t msg;
      for (;;) {
        if (!socket.recv(msg, zmq::recv_flags::dontwait)) {
          if (!wait || handled > 0) break;
          const auto left =
              std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
          if (left.count() <= 0) break;
          zmq::pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
          if (zmq::poll(&item, 1, left) <= 0) break;
          continue;
        }
        const Clock::time_point now = Clock::now();
        handleSubscription(msg, now);
        ++handled;
        if (now >= deadline) break;
      }
      if (pendingResends > 0) flushDeferred(Clock::now());
    } catch (const zmq::error_t&) {
      // EINTR or a closing context: nothing more to serve now.
    }
    return handled;
  }
};

Result<std::unique_ptr<Publisher>> Publisher::bind(Context& context, const std::string& given,
                                                   PublisherOptions options) {
  Result<std::string> checked = normaliseEndpoint(given, EndpointUse::kBind);
  if (!checked) return checked.status();
  const std::string& endpoint = checked.value();
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  impl->heartbeatTopic = wire::topicForHeartbeat(impl->options.stream);
  try {
    impl->socket = zmq::socket_t(context.impl().zmq, zmq::socket_type::xpub);
    impl->socket.set(zmq::sockopt::linger, 0);
    impl->socket.set(zmq::sockopt::sndhwm, impl->options.sendHighWaterMark);
    impl->socket.set(zmq::sockopt::xpub_verbose, 1);
    // Subscriptions take effect only when handleSubscription() admits them.
    impl->socket.set(zmq::sockopt::xpub_manual, 1);
    // Nothing longer than a subscription to the longest topic is read from a peer: a longer
    // message disconnects it before libzmq buffers it.
    impl->socket.set(zmq::sockopt::maxmsgsize, kMaxInboundSubscriptionBytes);
    impl->socket.set(zmq::sockopt::handshake_ivl, impl->options.handshakeTimeoutMs);
    // Inbound (subscriptions) per peer: libzmq moves a peer's queued subscriptions into one
    // shared FIFO whenever it serves that peer, so a short per-peer queue keeps a flood from
    // piling up there (and from queueing ahead of other peers' subscriptions).
    impl->socket.set(zmq::sockopt::rcvhwm, kSubscriptionQueuePerPeer);
    if (impl->options.curve) {
      auto binding = detail::configureCurveServer(context.impl(), impl->socket, *impl->options.curve);
      if (!binding) return Error{endpoint + ": " + binding.error()};
      impl->curve = std::move(binding.value());
    }
    impl->socket.bind(endpoint);
    impl->endpoint = impl->socket.get(zmq::sockopt::last_endpoint);
  } catch (const zmq::error_t& e) {
    return makeError(ErrorCode::kNetwork, endpoint + ": cannot bind publisher: " + detail::bindHint(e));
  }
  return std::unique_ptr<Publisher>(new Publisher(std::move(impl)));
}

Publisher::Publisher(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Publisher::~Publisher() = default;

const std::string& Publisher::endpoint() const { return impl_->endpoint; }

bool Publisher::publish(std::string_view topic, std::span<const std::uint8_t> payload) {
  if (wire::isSticky(topic)) {
    auto it = impl_->lastValue.find(topic);
    if (it == impl_->lastValue.end())
      it = impl_->lastValue.emplace(std::string(topic), Impl::Cached{}).first;
    it->second.payload.assign(payload.begin(), payload.end());
    // The fresh value reaches every subscriber, the waiting late joiner too.
    if (it->second.pending) {
      it->second.pending = false;
      --impl_->pendingResends;
    }
  }
  return impl_->sendCounted(topic, payload);
}

bool Publisher::write(std::string_view topic, std::span<const std::uint8_t> payload,
                      std::uint64_t /*logTimeNs*/) {
  return publish(topic, payload);
}

bool Publisher::wants(std::string_view topic) const {
  // Subscriptions are read in publish(), heartbeat() and pump(): at most a frame old here.
  return impl_->own.covers(topic) || impl_->others.covers(topic);
}

bool Publisher::publish(std::string_view topic, std::string_view payload) {
  return publish(topic, std::span<const std::uint8_t>(
                            reinterpret_cast<const std::uint8_t*>(payload.data()),
                            payload.size()));
}

void Publisher::forgetLastValues(std::string_view prefix) {
  std::erase_if(impl_->lastValue, [&](const auto& entry) {
    if (!std::string_view(entry.first).starts_with(prefix)) return false;
    if (entry.second.pending) --impl_->pendingResends;
    return true;
  });
}

bool Publisher::heartbeat(std::span<const std::uint8_t> payload) {
  return impl_->sendCounted(impl_->heartbeatTopic, payload);
}

int Publisher::pump(std::chrono::milliseconds wait) {
  return impl_->serve(std::max<Impl::Clock::duration>(
                          wait, std::chrono::duration_cast<Impl::Clock::duration>(
                                    impl_->options.subscriptionBudget)),
                      wait.count() > 0);
}

PublisherStats Publisher::stats() const {
  PublisherStats s = impl_->stats;
  if (impl_->curve) {
    s.authRefused = impl_->curve->domain->refused.load();
    s.authAdmitted = impl_->curve->domain->admitted.load();
  }
  return s;
}

TopicCounters sumWithPrefix(const std::map<std::string, TopicCounters, std::less<>>& perTopic,
                            std::string_view prefix) {
  TopicCounters sum;
  for (const auto& [topic, c] : perTopic) {
    if (!std::string_view(topic).starts_with(prefix)) continue;
    sum.messages += c.messages;
    sum.bytes += c.bytes;
  }
  return sum;
}

TopicCounters Publisher::sent(std::string_view prefix) const {
  return sumWithPrefix(impl_->perTopic, prefix);
}

const std::map<std::string, TopicCounters, std::less<>>& Publisher::sentPerTopic() const {
  return impl_->perTopic;
}

}  // namespace ls::net
