#include "ls/net/stream_client.h"

#include <algorithm>
#include <chrono>
#include <set>

#include "ls/wire/stream_writer.h"

namespace ls::net {

struct StreamClient::Impl {
  StreamClientOptions options;
  std::unique_ptr<Subscriber> sub;
  wire::FrameReceiver receiver;
  std::set<std::string, std::less<>> subscribed;

  explicit Impl(const StreamClientOptions& o)
      : options(o),
        receiver(wire::FrameReceiverOptions{o.stream, o.budget, o.subscriber.rateWindowSeconds,
                                            o.backdrop}) {}

  // Subscribes to exactly the receiver's topics (they change with StreamInfo and the budget).
  Status follow() {
    const std::vector<std::string>& want = receiver.topics();
    for (auto it = subscribed.begin(); it != subscribed.end();) {
      if (std::find(want.begin(), want.end(), *it) == want.end()) {
        (void)sub->unsubscribe(*it);
        it = subscribed.erase(it);
      } else {
        ++it;
      }
    }
    for (const std::string& t : want) {
      if (subscribed.count(t)) continue;
      if (Status st = sub->subscribe(t); !st) return st;
      subscribed.insert(t);
    }
    return {};
  }
};

StreamClient::StreamClient(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
StreamClient::~StreamClient() = default;

Result<std::unique_ptr<StreamClient>> StreamClient::connect(Context& context,
                                                            const std::string& endpoint,
                                                            const StreamClientOptions& options) {
  if (!wire::validStreamId(options.stream)) {
    return Error{"stream id '" + options.stream + "' is not valid"};
  }
  auto impl = std::make_unique<Impl>(options);
  Result<std::unique_ptr<Subscriber>> sub = Subscriber::connect(context, endpoint, options.subscriber);
  if (!sub) return Error{sub.error()};
  impl->sub = std::move(sub.value());
  if (Status st = impl->follow(); !st) return Error{st.error()};
  return std::unique_ptr<StreamClient>(new StreamClient(std::move(impl)));
}

std::optional<ClientFrame> StreamClient::poll(std::chrono::milliseconds wait) {
  Impl& s = *impl_;
  // The first message may take `wait`; then drain what is queued without waiting.
  for (std::chrono::milliseconds w = wait;; w = std::chrono::milliseconds(0)) {
    std::optional<Message> msg = s.sub->receive(w);
    if (!msg) break;
    s.receiver.feed(msg->topic, msg->payload, wire::monotonicNowNs());
    // A new StreamInfo may change the layers: subscribe before the next frame's layers come.
    (void)s.follow();
  }
  s.receiver.tick(wire::monotonicNowNs());
  (void)s.follow();
  return s.receiver.take();
}

const std::optional<wire::StreamInfoData>& StreamClient::info() const {
  return impl_->receiver.info();
}
const wire::FrameReceiver& StreamClient::receiver() const { return impl_->receiver; }
std::optional<std::string> StreamClient::takeEvent() { return impl_->receiver.takeEvent(); }
int StreamClient::layers() const { return impl_->receiver.layers(); }
int StreamClient::level() const { return impl_->receiver.level(); }
const std::string& StreamClient::choiceReason() const { return impl_->receiver.choiceReason(); }
std::optional<wire::StatsData> StreamClient::takeStats() { return impl_->receiver.takeStats(); }
std::optional<wire::EnvironmentImageData> StreamClient::takeBackdrop() {
  return impl_->receiver.takeBackdrop();
}
const std::optional<wire::StatsData>& StreamClient::latestStats() const {
  return impl_->receiver.lastStats();
}
std::uint64_t StreamClient::missedFrames() const {
  return impl_->receiver.stats().missedFrames;  // gaps include frames replaced in the mailbox
}
bool StreamClient::serverSilent() const {
  return impl_->sub->silentFor() > impl_->options.silence;
}
const Subscriber& StreamClient::subscriber() const { return *impl_->sub; }

}  // namespace ls::net
