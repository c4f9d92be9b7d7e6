#include "ls/net/stream_client.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <map>
#include <set>
#include <string_view>
#include <utility>

#include "ls/wire/stream_writer.h"
#include "ls/wire/topic.h"

namespace ls::net {

namespace {

// Bytes received on one topic kind over a sliding window, and since when it is subscribed.
struct Traffic {
  std::deque<std::pair<std::uint64_t, std::size_t>> arrivals;  // (ns, bytes), within the window
  std::size_t bytes = 0;                                        // their sum
  std::optional<std::uint64_t> since;                           // subscribed since (ns)

  void add(std::uint64_t ns, std::size_t n) {
    arrivals.emplace_back(ns, n);
    bytes += n;
  }
  void prune(std::uint64_t nowNs, std::uint64_t windowNs) {
    while (!arrivals.empty() && arrivals.front().first + windowNs < nowNs) {
      bytes -= arrivals.front().second;
      arrivals.pop_front();
    }
  }
};

}  // namespace

struct StreamClient::Impl {
  StreamClientOptions options;
  std::unique_ptr<Subscriber> sub;
  wire::FrameReceiver receiver;
  std::set<std::string, std::less<>> subscribed;
  std::uint64_t windowNs;
  std::map<int, Traffic> levels;  // per level topic
  Traffic other;                  // every other topic
  std::uint64_t startNs = wire::monotonicNowNs();

  explicit Impl(const StreamClientOptions& o)
      : options(o),
        receiver(wire::FrameReceiverOptions{o.stream, o.budget, o.subscriber.rateWindowSeconds,
                                            o.backdrop}),
        windowNs(static_cast<std::uint64_t>(std::max(0.05, o.subscriber.rateWindowSeconds) * 1e9)) {}

  void count(std::string_view topic, std::size_t n, std::uint64_t ns) {
    const wire::TopicParts parts = wire::parseTopic(topic);
    if (parts.kind == wire::TopicKind::kLevel && parts.level) {
      levels[*parts.level].add(ns, n);
    } else {
      other.add(ns, n);
    }
  }
  void prune(std::uint64_t ns) {
    other.prune(ns, windowNs);
    for (auto& [k, t] : levels) t.prune(ns, windowNs);
  }
  // A level topic was (un)subscribed: its measurement starts (or stops) now.
  void track(const std::string& topic, bool on) {
    const wire::TopicParts parts = wire::parseTopic(topic);
    if (parts.kind != wire::TopicKind::kLevel || !parts.level) return;
    Traffic& t = levels[*parts.level];
    t.since = on ? std::optional<std::uint64_t>(wire::monotonicNowNs()) : std::nullopt;
    if (on) {
      t.arrivals.clear();
      t.bytes = 0;
    }
  }

  // Subscribes to exactly the receiver's topics (they change with StreamInfo and the budget).
  Status follow() {
    const std::vector<std::string>& want = receiver.topics();
    for (auto it = subscribed.begin(); it != subscribed.end();) {
      if (std::find(want.begin(), want.end(), *it) == want.end()) {
        (void)sub->unsubscribe(*it);
        track(*it, false);
        it = subscribed.erase(it);
      } else {
        ++it;
      }
    }
    for (const std::string& t : want) {
      if (subscribed.count(t)) continue;
      if (Status st = sub->subscribe(t); !st) return st;
      subscribed.insert(t);
      track(t, true);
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
    const std::uint64_t ns = wire::monotonicNowNs();
    s.count(msg->topic, msg->topic.size() + msg->payload.size(), ns);
    s.receiver.feed(msg->topic, msg->payload, ns);
    // A new StreamInfo may change the layers: subscribe before the next frame's layers come.
    (void)s.follow();
  }
  s.receiver.tick(wire::monotonicNowNs());
  s.prune(wire::monotonicNowNs());
  (void)s.follow();
  return s.receiver.take();
}

bool StreamClient::requestLevel(int level, std::string why) {
  if (!impl_->receiver.requestLevel(level, std::move(why))) return false;
  (void)impl_->follow();  // the new level's topic now; the old one goes with its first frame
  return true;
}
int StreamClient::pendingLevel() const { return impl_->receiver.pendingLevel(); }

std::optional<double> StreamClient::measuredLevelBytesPerSecond(int level) const {
  const auto it = impl_->levels.find(level);
  if (it == impl_->levels.end() || !it->second.since) return std::nullopt;
  const std::uint64_t now = wire::monotonicNowNs();
  if (now < *it->second.since + impl_->windowNs) return std::nullopt;
  return static_cast<double>(it->second.bytes) * 1e9 / static_cast<double>(impl_->windowNs);
}

double StreamClient::measuredOtherBytesPerSecond() const {
  if (wire::monotonicNowNs() < impl_->startNs + impl_->windowNs) return 0.0;
  return static_cast<double>(impl_->other.bytes) * 1e9 / static_cast<double>(impl_->windowNs);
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
