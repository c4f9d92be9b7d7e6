#include "ls/net/publisher.h"

#include <zmq.hpp>

#include "context_impl.h"
#include "ls/wire/topic.h"
#include "zap.h"

namespace ls::net {

struct Publisher::Impl {
  PublisherOptions options;
  std::unique_ptr<detail::CurveServerBinding> curve;  // outlives the socket (declared first)
  zmq::socket_t socket;
  std::string endpoint;
  std::string heartbeatTopic;
  PublisherStats stats;
  std::map<std::string, TopicCounters, std::less<>> perTopic;
  std::map<std::string, std::vector<std::uint8_t>, std::less<>> lastValue;  // sticky topics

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
    serve();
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

  // One subscription message: byte 1 = subscribe, 0 = unsubscribe, then the prefix.
  void handleSubscription(const zmq::message_t& msg) {
    if (msg.size() == 0) return;
    const auto* data = static_cast<const char*>(msg.data());
    if (data[0] == 0) {
      ++stats.unsubscriptions;
      return;
    }
    if (data[0] != 1) return;
    ++stats.subscriptions;
    const std::string_view prefix(data + 1, msg.size() - 1);
    // Last-value cache: re-send every sticky topic this prefix covers.
    for (const auto& [topic, payload] : lastValue) {
      if (!std::string_view(topic).starts_with(prefix)) continue;
      if (send(topic, payload)) ++stats.cacheResends;
    }
  }

  // Reads every pending subscription message, waiting up to `wait` for the first.
  int serve(std::chrono::milliseconds wait = std::chrono::milliseconds(0)) {
    int handled = 0;
    try {
      if (wait.count() > 0) {
        zmq::pollitem_t item{socket.handle(), 0, ZMQ_POLLIN, 0};
        if (zmq::poll(&item, 1, wait) <= 0) return 0;
      }
      zmq::message_t msg;
      while (socket.recv(msg, zmq::recv_flags::dontwait)) {
        handleSubscription(msg);
        ++handled;
      }
    } catch (const zmq::error_t&) {
      // EINTR or a closing context: nothing more to serve now.
    }
    return handled;
  }
};

Result<std::unique_ptr<Publisher>> Publisher::bind(Context& context, const std::string& endpoint,
                                                   PublisherOptions options) {
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  impl->heartbeatTopic = wire::topicForHeartbeat(impl->options.stream);
  try {
    impl->socket = zmq::socket_t(context.impl().zmq, zmq::socket_type::xpub);
    impl->socket.set(zmq::sockopt::linger, 0);
    impl->socket.set(zmq::sockopt::sndhwm, impl->options.sendHighWaterMark);
    impl->socket.set(zmq::sockopt::xpub_verbose, 1);
    if (impl->options.curve) {
      auto binding = detail::configureCurveServer(context.impl(), impl->socket, *impl->options.curve);
      if (!binding) return Error{endpoint + ": " + binding.error()};
      impl->curve = std::move(binding.value());
    }
    impl->socket.bind(endpoint);
    impl->endpoint = impl->socket.get(zmq::sockopt::last_endpoint);
  } catch (const zmq::error_t& e) {
    return Error{endpoint + ": cannot bind publisher: " + e.what()};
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
      it = impl_->lastValue.emplace(std::string(topic), std::vector<std::uint8_t>{}).first;
    it->second.assign(payload.begin(), payload.end());
  }
  return impl_->sendCounted(topic, payload);
}

bool Publisher::write(std::string_view topic, std::span<const std::uint8_t> payload,
                      std::uint64_t /*logTimeNs*/) {
  return publish(topic, payload);
}

bool Publisher::publish(std::string_view topic, std::string_view payload) {
  return publish(topic, std::span<const std::uint8_t>(
                            reinterpret_cast<const std::uint8_t*>(payload.data()),
                            payload.size()));
}

void Publisher::forgetLastValues(std::string_view prefix) {
  std::erase_if(impl_->lastValue, [&](const auto& entry) {
    return std::string_view(entry.first).starts_with(prefix);
  });
}

bool Publisher::heartbeat(std::span<const std::uint8_t> payload) {
  return impl_->sendCounted(impl_->heartbeatTopic, payload);
}

int Publisher::pump(std::chrono::milliseconds wait) { return impl_->serve(wait); }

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
