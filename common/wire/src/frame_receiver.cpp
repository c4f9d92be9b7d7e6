#include "ls/wire/frame_receiver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "ls/wire/topic.h"

namespace ls::wire {
namespace {

bool sameStream(const StreamInfoData& a, const StreamInfoData& b) {
  return a.lightCount == b.lightCount && a.layerBoundaries == b.layerBoundaries &&
         a.method == b.method && a.pattern == b.pattern && a.filter == b.filter &&
         a.fps == b.fps && a.polarWidth == b.polarWidth && a.polarHeight == b.polarHeight &&
         a.source == b.source && a.calibration == b.calibration &&
         a.wallClockOffsetNs == b.wallClockOffsetNs && a.serverVersion == b.serverVersion;
}

std::string describeInfo(const StreamInfoData& i) {
  std::string s = std::to_string(i.lightCount) + " lights in " +
                  std::to_string(i.layerBoundaries.size()) + " layers, " + i.method;
  if (!i.pattern.empty()) s += "/" + i.pattern;
  char fps[32];
  std::snprintf(fps, sizeof fps, "%g", static_cast<double>(i.fps));
  s += ", " + std::string(fps) + " fps, filter " + (i.filter.empty() ? "none" : i.filter);
  return s;
}

RejectReason decodeFailure(const std::string& error) {
  return error.find("major version") != std::string::npos ? RejectReason::kOtherMajor
                                                          : RejectReason::kMalformed;
}

}  // namespace

const char* rejectReasonName(RejectReason r) {
  switch (r) {
    case RejectReason::kMalformed: return "malformed";
    case RejectReason::kOtherMajor: return "schema major version differs";
    case RejectReason::kWrongStream: return "wrong stream id";
    case RejectReason::kWrongLayer: return "layer differs from topic";
    case RejectReason::kUnknownTopic: return "unknown topic";
    case RejectReason::kNoInfo: return "before StreamInfo";
    case RejectReason::kStale: return "stale";
    case RejectReason::kDuplicate: return "duplicate";
    case RejectReason::kInconsistent: return "inconsistent";
    case RejectReason::kSequenceJump: return "sequence out of range";
    case RejectReason::kPowerMismatch: return "lights exceed total_rgb";
    case RejectReason::kNotFinite: return "not finite after rescaling";
    case RejectReason::kCount: break;
  }
  return "?";
}

std::uint64_t ReceiverStats::rejectedTotal() const {
  std::uint64_t n = 0;
  for (const std::uint64_t r : rejected) n += r;
  return n;
}

std::string ReceiverStats::describeRejections() const {
  const std::uint64_t total = rejectedTotal();
  if (total == 0) return "";
  std::string s = std::to_string(total) + " rejected:";
  bool first = true;
  for (std::size_t k = 0; k < rejected.size(); ++k) {
    if (rejected[k] == 0) continue;
    s += (first ? " " : ", ") + std::to_string(rejected[k]) + " " +
         rejectReasonName(static_cast<RejectReason>(k));
    first = false;
  }
  if (rejected[static_cast<std::size_t>(RejectReason::kOtherMajor)] > 0)
    s += " (upgrade the older side)";
  return s;
}

FrameReceiver::FrameReceiver(FrameReceiverOptions options) : options_(std::move(options)) {
  infoTopic_ = topicForInfo(options_.stream);
  heartbeatTopic_ = topicForHeartbeat(options_.stream);
  statsTopic_ = topicForStats(options_.stream);
  topics_ = {infoTopic_, heartbeatTopic_, statsTopic_};
}

double FrameReceiver::estimateBytesPerSecond(const StreamInfoData& info, int layers) {
  // Per layer: its packed lights (6 bytes each) plus a header and topic of ~120 bytes.
  const auto& b = info.layerBoundaries;
  const int k = std::clamp(layers, 0, static_cast<int>(b.size()));
  const double lights = k > 0 ? static_cast<double>(b[static_cast<std::size_t>(k - 1)]) : 0.0;
  const double perFrame = lights * static_cast<double>(kBytesPerLightEqual) + 120.0 * k;
  return perFrame * static_cast<double>(info.fps);
}

void FrameReceiver::feed(std::string_view topic, std::span<const std::uint8_t> payload,
                         std::uint64_t receiveNs) {
  ++counters_.messages;
  counters_.bytes += topic.size() + payload.size();
  if (!windowStarted_) {
    windowStarted_ = true;
    windowStartNs_ = receiveNs;
    lastChangeNs_ = receiveNs;
  }
  windowBytes_ += topic.size() + payload.size();

  const TopicParts parts = parseTopic(topic);
  if (parts.kind == TopicKind::kOther || parts.stream != options_.stream) {
    reject(RejectReason::kUnknownTopic);
    return;
  }
  switch (parts.kind) {
    case TopicKind::kInfo:
      onInfo(payload);
      return;
    case TopicKind::kLayer:
      onLayer(*parts.layer, payload, receiveNs);
      return;
    case TopicKind::kHeartbeat: {
      Result<HeartbeatData> hb = decodeHeartbeat(payload);
      if (!hb) return reject(decodeFailure(hb.error()));
      if (hb->streamId != options_.stream) return reject(RejectReason::kWrongStream);
      heartbeat_ = std::move(hb.value());
      ++counters_.heartbeats;
      return;
    }
    case TopicKind::kStats: {
      Result<StatsData> st = decodeStats(payload);
      if (!st) return reject(decodeFailure(st.error()));
      if (st->streamId != options_.stream) return reject(RejectReason::kWrongStream);
      stats_ = std::move(st.value());
      ++counters_.stats;
      return;
    }
    case TopicKind::kOther:
      break;
  }
}

void FrameReceiver::onInfo(std::span<const std::uint8_t> payload) {
  Result<StreamInfoData> decoded = decodeStreamInfo(payload);
  if (!decoded) return reject(decodeFailure(decoded.error()));
  if (decoded->streamId != options_.stream) return reject(RejectReason::kWrongStream);
  if (!info_) {
    info_ = std::move(decoded.value());
    counters_.segments = 1;
    events_.push_back("segment 0: " + describeInfo(*info_));
    choose();
    return;
  }
  if (sameStream(*info_, decoded.value())) return;  // the periodic repeat
  info_ = std::move(decoded.value());
  newSegment("new stream info: " + describeInfo(*info_));
  choose();
}

namespace {

// Sequence numbers a stream may advance by in `elapsedNs` at `fps`: twice the nominal rate
// plus 64 frames (reordering, a burst after a stall, a server slightly faster than nominal).
std::uint64_t allowedAdvance(float fps, std::uint64_t elapsedNs) {
  const double rate = fps > 0.0f ? static_cast<double>(fps) : 1000.0;
  const double frames = 2.0 * rate * static_cast<double>(elapsedNs) * 1e-9;
  return 64u + static_cast<std::uint64_t>(std::min(frames, 1e15));
}

double luminance(const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

// Relative bound on the luminance of decoded lights against total_rgb: the wire quantises each
// light's luminance (16-bit log code, or Phi_Y / N) far more finely than this.
constexpr double kPowerTolerance = 0.01;

}  // namespace

void FrameReceiver::onLayer(int topicLayer, std::span<const std::uint8_t> payload,
                            std::uint64_t receiveNs) {
  Result<DecodedLayer> layer = decodeLayer(payload);
  if (!layer) return reject(decodeFailure(layer.error()));
  if (layer->meta.streamId != options_.stream) return reject(RejectReason::kWrongStream);
  if (layer->layer != topicLayer) return reject(RejectReason::kWrongLayer);
  if (!info_) return reject(RejectReason::kNoInfo);
  // A frame of another light count than StreamInfo's: a restarted server whose new StreamInfo
  // has not arrived yet (it comes from the cache on reconnection, and every second).
  if (layer->lightCount != info_->lightCount) return reject(RejectReason::kInconsistent);
  const std::uint64_t seq = layer->meta.sequence;
  if (lastSequence_ && seq > *lastSequence_ &&
      seq - *lastSequence_ >
          allowedAdvance(info_->fps, receiveNs - std::min(receiveNs, lastSequenceNs_)))
    return reject(RejectReason::kSequenceJump);
  // An incomplete frame held under a sequence far ahead of this one (the first layer of a
  // segment carried an absurd number): drop it, so it cannot hold back the stream behind it.
  if (const std::optional<std::uint64_t> held = assembler_.sequence();
      held && *held > seq && *held - seq > 64 && !(lastTaken_ && *lastTaken_ == *held)) {
    assembler_.reset();
    reject(RejectReason::kSequenceJump);
    lastSequence_.reset();
  }
  if (lastTaken_ && seq <= *lastTaken_) {
    // A cache re-send of a frame handed out already, or a restarted server counting from 0.
    if (*lastTaken_ - seq < 2) return reject(RejectReason::kStale);
    newSegment("sequence went back from " + std::to_string(*lastTaken_) + " to " +
               std::to_string(seq) + " (restarted stream)");
  }
  switch (assembler_.add(std::move(layer.value()))) {
    case FrameAssembler::AddResult::Accepted:
      if (!lastSequence_ || seq >= *lastSequence_) {
        lastSequence_ = seq;
        lastSequenceNs_ = receiveNs;
      }
      break;
    case FrameAssembler::AddResult::Duplicate:
      return reject(RejectReason::kDuplicate);
    case FrameAssembler::AddResult::Stale:
      return reject(RejectReason::kStale);
    case FrameAssembler::AddResult::Inconsistent:
      return reject(RejectReason::kInconsistent);
  }
  // A layer beyond those taken changes nothing of the frame handed out (and must not count
  // the same refused frame again).
  if (topicLayer >= layers_) return;
  std::optional<AssembledFrame> frame = assembler_.frame(layers_);
  if (!frame) return;
  const int frameLayers = static_cast<int>(layerBoundaries(frame->lightCount).size());
  if (frame->layers < std::min(layers_, frameLayers)) return;
  if (pending_ && pending_->meta.sequence >= frame->meta.sequence) return;
  for (const glm::vec3& c : frame->lights.rgb)
    if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z))
      return reject(RejectReason::kNotFinite);
  // The decoded luminance against the frame's own total: a prefix of non-negative lights
  // cannot carry more than the whole frame (the assembler's lights are rescaled by N / n_k).
  const double totalY = luminance(frame->totalRgb);
  const double n = static_cast<double>(frame->lights.size());
  const double prefixY =
      frame->lightCount > 0 ? luminance(frame->lights.totalRgb()) * n /
                                  static_cast<double>(frame->lightCount)
                            : 0.0;
  if (!std::isfinite(prefixY) || prefixY > totalY * (1.0 + kPowerTolerance) + 1e-30)
    return reject(RejectReason::kPowerMismatch);
  if (pending_) ++counters_.replaced;
  ReceivedFrame out;
  out.meta = std::move(frame->meta);
  out.lightCount = frame->lightCount;
  out.layers = frame->layers;
  out.estimatedError = frame->estimatedError;
  out.segment = segment_;
  out.lights = keep_ < frame->lights.size() ? frame->lights.prefix(keep_)
                                            : std::move(frame->lights);
  for (const glm::vec3& c : out.lights.rgb)
    if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z))
      return reject(RejectReason::kNotFinite);
  pending_ = std::move(out);
}

std::optional<ReceivedFrame> FrameReceiver::take() {
  if (!pending_) return std::nullopt;
  std::optional<ReceivedFrame> out = std::move(pending_);
  pending_.reset();
  const std::uint64_t seq = out->meta.sequence;
  if (lastTaken_ && seq > *lastTaken_ + 1) counters_.missedFrames += seq - *lastTaken_ - 1;
  lastTaken_ = seq;
  ++counters_.frames;
  return out;
}

std::optional<std::string> FrameReceiver::takeEvent() {
  if (events_.empty()) return std::nullopt;
  std::string e = std::move(events_.front());
  events_.erase(events_.begin());
  return e;
}

void FrameReceiver::newSegment(std::string why) {
  ++segment_;
  ++counters_.segments;
  assembler_.reset();
  pending_.reset();
  lastTaken_.reset();
  lastSequence_.reset();
  events_.push_back("segment " + std::to_string(segment_) + ": " + std::move(why));
}

void FrameReceiver::setLayers(int layers) {
  layers_ = layers;
  topics_ = {infoTopic_, heartbeatTopic_, statsTopic_};
  for (int k = 0; k < layers_; ++k) topics_.push_back(topicForLayer(options_.stream, k));
}

void FrameReceiver::choose() {
  const auto& b = info_->layerBoundaries;
  const int count = static_cast<int>(b.size());
  const ReceiverBudget& want = options_.budget;
  int layers = count;
  if (want.lights > 0) {
    layers = layersForLights(info_->lightCount, want.lights);
  } else if (want.layers > 0) {
    layers = std::min(want.layers, count);
  } else if (want.bytesPerSecond > 0.0) {
    layers = std::min(1, count);  // at least the first layer, whatever the budget
    while (layers < count && estimateBytesPerSecond(*info_, layers + 1) <= want.bytesPerSecond)
      ++layers;
  }
  setLayers(layers);
  keep_ = want.lights > 0 ? std::min(want.lights, info_->lightCount)
                          : (layers > 0 ? b[static_cast<std::size_t>(layers - 1)] : 0);
}

void FrameReceiver::tick(std::uint64_t nowNs) {
  if (!windowStarted_) return;
  const double windowNs = 1e9 * options_.rateWindowSeconds;
  const double elapsed = static_cast<double>(nowNs - windowStartNs_);
  if (nowNs > windowStartNs_ && elapsed >= windowNs) {
    rate_ = static_cast<double>(windowBytes_) * 1e9 / elapsed;
    windowBytes_ = 0;
    windowStartNs_ = nowNs;
  }
  // A byte-rate budget is first met by StreamInfo's estimate, then by what actually arrives:
  // above the budget for a whole window, the top layer goes; well below it (and the estimate
  // of one more layer fits), one comes back. One change per two rate windows at most.
  const double budget = options_.budget.bytesPerSecond;
  if (!(budget > 0.0) || !info_ || options_.budget.lights > 0 || options_.budget.layers > 0)
    return;
  if (static_cast<double>(nowNs - lastChangeNs_) < 2.0 * windowNs) return;
  const int count = static_cast<int>(info_->layerBoundaries.size());
  const double more = estimateBytesPerSecond(*info_, layers_ + 1);
  const double now = std::max(1.0, estimateBytesPerSecond(*info_, layers_));
  if (rate_ > budget && layers_ > 1) {
    setLayers(layers_ - 1);
  } else if (rate_ < 0.5 * budget && layers_ < count && more <= budget &&
             rate_ * more / now <= budget) {
    setLayers(layers_ + 1);
  } else {
    return;
  }
  lastChangeNs_ = nowNs;
  keep_ = info_->layerBoundaries[static_cast<std::size_t>(layers_ - 1)];
  assembler_.reset();  // frames held so far were assembled for the other layer count
  pending_.reset();
}

}  // namespace ls::wire
