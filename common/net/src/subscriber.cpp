#include "ls/net/subscriber.h"

#include "ls/net/endpoint.h"

#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "context_impl.h"
#include "zap.h"

namespace ls::net {

struct Subscriber::Impl {
  SubscriberOptions options;
  zmq::socket_t socket;
  std::map<std::string, TopicCounters, std::less<>> perTopic;
  std::deque<std::pair<Clock::time_point, std::uint64_t>> recent;  // (arrival, bytes)
  std::uint64_t recentBytes = 0;
  Clock::time_point lastMessage = Clock::now();
  std::uint64_t malformed = 0;

  // Moving window: drop arrivals older than rateWindowSeconds.
  void trim(Clock::time_point now) {
    const auto window = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(options.rateWindowSeconds));
    while (!recent.empty() && now - recent.front().first > window) {
      recentBytes -= recent.front().second;
      recent.pop_front();
    }
  }
};

Result<std::unique_ptr<Subscriber>> Subscriber::connect(Context& context,
                                                        const std::string& given,
                                                        SubscriberOptions options) {
  Result<std::string> checked = normaliseEndpoint(given, EndpointUse::kConnect);
  if (!checked) return checked.status();
  const std::string& endpoint = checked.value();
  if (!(options.rateWindowSeconds > 0.0)) return Error{"subscriber: rate window must be > 0"};
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  try {
    impl->socket = zmq::socket_t(context.impl().zmq, zmq::socket_type::sub);
    impl->socket.set(zmq::sockopt::linger, 0);
    impl->socket.set(zmq::sockopt::rcvhwm, impl->options.receiveHighWaterMark);
    impl->socket.set(zmq::sockopt::reconnect_ivl, impl->options.reconnectIntervalMs);
    impl->socket.set(zmq::sockopt::reconnect_ivl_max, impl->options.reconnectIntervalMaxMs);
    // A frame longer than the decoder accepts disconnects the sender before it is buffered.
    impl->socket.set(zmq::sockopt::maxmsgsize, kMaxInboundMessageBytes);
    impl->socket.set(zmq::sockopt::handshake_ivl, impl->options.handshakeTimeoutMs);
    if (impl->options.curve) {
      if (Status s = detail::configureCurveClient(impl->socket, *impl->options.curve); !s)
        return Error{endpoint + ": " + s.error()};
    }
    impl->socket.connect(endpoint);
  } catch (const zmq::error_t& e) {
    return Error{endpoint + ": cannot connect subscriber: " + e.what()};
  }
  impl->lastMessage = Clock::now();
  return std::unique_ptr<Subscriber>(new Subscriber(std::move(impl)));
}

Subscriber::Subscriber(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Subscriber::~Subscriber() = default;

Status Subscriber::subscribe(std::string_view prefix) {
  try {
    impl_->socket.set(zmq::sockopt::subscribe, prefix);
  } catch (const zmq::error_t& e) {
    return Error{"subscribe '" + std::string(prefix) + "': " + e.what()};
  }
  return {};
}

Status Subscriber::unsubscribe(std::string_view prefix) {
  try {
    impl_->socket.set(zmq::sockopt::unsubscribe, prefix);
  } catch (const zmq::error_t& e) {
    return Error{"unsubscribe '" + std::string(prefix) + "': " + e.what()};
  }
  return {};
}

std::optional<Message> Subscriber::receive(std::chrono::milliseconds timeout) {
  const Clock::time_point deadline = Clock::now() + timeout;
  try {
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - Clock::now());
      zmq::pollitem_t item{impl_->socket.handle(), 0, ZMQ_POLLIN, 0};
      if (zmq::poll(&item, 1, std::max(left, std::chrono::milliseconds(0))) <= 0)
        return std::nullopt;
      std::vector<zmq::message_t> frames;
      if (!zmq::recv_multipart(impl_->socket, std::back_inserter(frames),
                               zmq::recv_flags::dontwait))
        continue;
      const Clock::time_point now = Clock::now();
      impl_->lastMessage = now;
      if (frames.size() != 2) {
        ++impl_->malformed;
        if (now >= deadline) return std::nullopt;
        continue;
      }
      Message message;
      message.topic = frames[0].to_string();
      const auto* data = static_cast<const std::uint8_t*>(frames[1].data());
      message.payload.assign(data, data + frames[1].size());
      const std::uint64_t bytes = frames[0].size() + frames[1].size();
      auto it = impl_->perTopic.find(message.topic);
      if (it == impl_->perTopic.end())
        it = impl_->perTopic.emplace(message.topic, TopicCounters{}).first;
      ++it->second.messages;
      it->second.bytes += bytes;
      impl_->recent.emplace_back(now, bytes);
      impl_->recentBytes += bytes;
      impl_->trim(now);
      return message;
    }
  } catch (const zmq::error_t&) {
    // EINTR (a signal) or a closing context: report a timeout; the caller checks its flags.
    return std::nullopt;
  }
}

TopicCounters Subscriber::received(std::string_view prefix) const {
  return sumWithPrefix(impl_->perTopic, prefix);
}

const std::map<std::string, TopicCounters, std::less<>>& Subscriber::receivedPerTopic() const {
  return impl_->perTopic;
}

double Subscriber::bytesPerSecond() const {
  impl_->trim(Clock::now());
  return static_cast<double>(impl_->recentBytes) / impl_->options.rateWindowSeconds;
}

Subscriber::Clock::duration Subscriber::silentFor() const {
  return Clock::now() - impl_->lastMessage;
}

std::uint64_t Subscriber::malformed() const { return impl_->malformed; }

}  // namespace ls::net
