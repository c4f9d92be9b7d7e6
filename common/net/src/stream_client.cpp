#include "ls/net/stream_client.h"

#include <algorithm>
#include <chrono>

namespace ls::net {

struct StreamClient::Impl {
  StreamClientOptions options;
  std::unique_ptr<Subscriber> sub;
  std::optional<wire::StreamInfoData> info;
  wire::FrameAssembler assembler;
  int layers = 0;
  std::size_t keep = 0;  // lights returned per frame
  std::optional<std::uint64_t> lastReturned;
  std::uint64_t missed = 0;
  std::chrono::steady_clock::time_point lastChange = std::chrono::steady_clock::now();

  // A byte-rate budget is first met by StreamInfo's estimate, then by what actually arrives:
  // above the budget for a whole rate window, the top layer goes; well below it (and the
  // estimate of one more layer fits), one comes back. One change per rate window at most.
  void adapt() {
    const double budget = options.budget.bytesPerSecond;
    if (!(budget > 0.0) || !info || options.budget.lights > 0 || options.budget.layers > 0) return;
    const auto now = std::chrono::steady_clock::now();
    const auto window = std::chrono::duration<double>(2.0 * options.subscriber.rateWindowSeconds);
    if (now - lastChange < window) return;
    const double measured = sub->bytesPerSecond();
    const int count = static_cast<int>(info->layerBoundaries.size());
    if (measured > budget && layers > 1) {
      --layers;
      (void)sub->unsubscribe(wire::topicForLayer(options.stream, layers));
      lastChange = now;
    } else if (measured < 0.5 * budget && layers < count &&
               estimateBytesPerSecond(*info, layers + 1) <= budget &&
               measured * estimateBytesPerSecond(*info, layers + 1) /
                       std::max(1.0, estimateBytesPerSecond(*info, layers)) <= budget) {
      (void)sub->subscribe(wire::topicForLayer(options.stream, layers));
      ++layers;
      lastChange = now;
    } else {
      return;
    }
    keep = info->layerBoundaries[static_cast<std::size_t>(layers - 1)];
    assembler.reset();  // frames held so far were assembled for the other layer count
  }

  Status choose() {
    const auto& b = info->layerBoundaries;
    const int count = static_cast<int>(b.size());
    const StreamBudget& want = options.budget;
    if (want.lights > 0) {
      layers = wire::layersForLights(info->lightCount, want.lights);
      keep = std::min(want.lights, info->lightCount);
    } else if (want.layers > 0) {
      layers = std::min(want.layers, count);
    } else if (want.bytesPerSecond > 0.0) {
      layers = 1;  // at least the first layer, whatever the budget
      while (layers < count && estimateBytesPerSecond(*info, layers + 1) <= want.bytesPerSecond) {
        ++layers;
      }
    } else {
      layers = count;
    }
    if (want.lights == 0) keep = layers > 0 ? b[static_cast<std::size_t>(layers - 1)] : 0;
    for (int k = 0; k < layers; ++k) {
      if (Status st = sub->subscribe(wire::topicForLayer(options.stream, k)); !st) return st;
    }
    return {};
  }
};

StreamClient::StreamClient(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
StreamClient::~StreamClient() = default;

double StreamClient::estimateBytesPerSecond(const wire::StreamInfoData& info, int layers) {
  // Per layer: its packed lights (6 bytes each) plus a header and topic of ~120 bytes.
  const auto& b = info.layerBoundaries;
  const int k = std::clamp(layers, 0, static_cast<int>(b.size()));
  const double lights = k > 0 ? static_cast<double>(b[static_cast<std::size_t>(k - 1)]) : 0.0;
  const double perFrame = lights * static_cast<double>(wire::kBytesPerLightEqual) + 120.0 * k;
  return perFrame * static_cast<double>(info.fps);
}

Result<std::unique_ptr<StreamClient>> StreamClient::connect(const std::string& endpoint,
                                                            const StreamClientOptions& options) {
  if (!wire::validStreamId(options.stream)) {
    return Error{"stream id '" + options.stream + "' is not valid"};
  }
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  Result<std::unique_ptr<Subscriber>> sub = Subscriber::connect(endpoint, options.subscriber);
  if (!sub) return Error{sub.error()};
  impl->sub = std::move(sub.value());
  for (const std::string& topic : {wire::topicForInfo(options.stream),
                                   wire::topicForHeartbeat(options.stream)}) {
    if (Status st = impl->sub->subscribe(topic); !st) return Error{st.error()};
  }
  return std::unique_ptr<StreamClient>(new StreamClient(std::move(impl)));
}

std::optional<ClientFrame> StreamClient::poll(std::chrono::milliseconds wait) {
  Impl& s = *impl_;
  const std::string infoTopic = wire::topicForInfo(s.options.stream);
  const std::string layerPrefix = wire::topicForStream(s.options.stream) + "layer/";
  std::optional<ClientFrame> newest;
  // The first message may take `wait`; then drain what is queued without waiting.
  for (std::chrono::milliseconds w = wait;; w = std::chrono::milliseconds(0)) {
    std::optional<Message> msg = s.sub->receive(w);
    if (!msg) break;
    const std::span<const std::uint8_t> bytes(msg->payload.data(), msg->payload.size());
    if (msg->topic == infoTopic) {
      Result<wire::StreamInfoData> decoded = wire::decodeStreamInfo(bytes);
      if (!decoded) continue;
      const bool first = !s.info.has_value();
      s.info = std::move(decoded.value());
      if (first) {
        if (Status st = s.choose(); !st) return std::nullopt;
      }
      continue;
    }
    if (!s.info || msg->topic.rfind(layerPrefix, 0) != 0) continue;
    Result<wire::DecodedLayer> layer = wire::decodeLayer(bytes);
    if (!layer) continue;
    const std::uint64_t seq = layer->meta.sequence;
    if (s.lastReturned && seq <= *s.lastReturned) {
      // A cache re-send of a frame we returned, or a restarted server counting from 0.
      if (*s.lastReturned - seq < 2) continue;
      s.lastReturned.reset();
      s.assembler.reset();
    }
    s.assembler.add(std::move(layer.value()));
    std::optional<wire::AssembledFrame> frame = s.assembler.frame(s.layers);
    if (!frame || frame->layers < s.layers) continue;
    // Complete: it replaces any older complete frame of this poll (the mailbox).
    if (newest && newest->meta.sequence >= seq) continue;
    ClientFrame out;
    out.meta = frame->meta;
    out.lightCount = frame->lightCount;
    out.layers = frame->layers;
    out.estimatedError = frame->estimatedError;
    out.lights = s.keep < frame->lights.size() ? frame->lights.prefix(s.keep)
                                               : std::move(frame->lights);
    newest = std::move(out);
  }
  s.adapt();
  if (newest) {
    const std::uint64_t seq = newest->meta.sequence;
    if (s.lastReturned && seq > *s.lastReturned + 1) s.missed += seq - *s.lastReturned - 1;
    s.lastReturned = seq;
  }
  return newest;
}

const std::optional<wire::StreamInfoData>& StreamClient::info() const { return impl_->info; }
int StreamClient::layers() const { return impl_->layers; }
std::uint64_t StreamClient::missedFrames() const { return impl_->missed; }
bool StreamClient::serverSilent() const {
  return impl_->sub->silentFor() > impl_->options.silence;
}
const Subscriber& StreamClient::subscriber() const { return *impl_->sub; }

}  // namespace ls::net
