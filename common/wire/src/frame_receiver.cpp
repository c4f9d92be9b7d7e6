#include "ls/wire/frame_receiver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "ls/wire/topic.h"

namespace ls::wire {
namespace {

// The same stream and description; the levels' error estimates change from frame to frame and
// do not count.
bool sameStream(const StreamInfoData& a, const StreamInfoData& b) {
  return a.lightCount == b.lightCount && a.layerBoundaries == b.layerBoundaries &&
         a.levels == b.levels && a.levelWeighting == b.levelWeighting &&
         a.method == b.method && a.pattern == b.pattern && a.filter == b.filter &&
         a.fps == b.fps && a.polarWidth == b.polarWidth && a.polarHeight == b.polarHeight &&
         a.source == b.source && a.calibration == b.calibration &&
         a.wallClockOffsetNs == b.wallClockOffsetNs && a.serverVersion == b.serverVersion;
}

std::string describeInfo(const StreamInfoData& i) {
  std::string s = std::to_string(i.lightCount) + " lights in ";
  if (!i.layerBoundaries.empty()) s += std::to_string(i.layerBoundaries.size()) + " layers";
  if (!i.layerBoundaries.empty() && !i.levels.empty()) s += " and ";
  if (!i.levels.empty())
    s += std::to_string(i.levels.size()) + " " +
         (i.levelWeighting.empty() ? std::string() : i.levelWeighting + " ") + "levels";
  s += ", " + i.method;
  if (!i.pattern.empty()) s += "/" + i.pattern;
  char fps[32];
  std::snprintf(fps, sizeof fps, "%g", static_cast<double>(i.fps));
  s += ", " + std::string(fps) + " fps, filter " + (i.filter.empty() ? "none" : i.filter);
  return s;
}

RejectReason decodeFailure(const std::string& error) {
  if (error.find("major version") != std::string::npos) return RejectReason::kOtherMajor;
  if (error.find(kExtentSizeError) != std::string::npos) return RejectReason::kExtentSize;
  return RejectReason::kMalformed;
}

}  // namespace

const char* streamWeightsName(StreamWeights w) {
  return w == StreamWeights::Cells ? "cells" : "equal";
}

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
    case RejectReason::kExtentSize: return "light_extent size differs from the light count";
    case RejectReason::kBackdropMalformed: return "backdrop malformed";
    case RejectReason::kBackdropOversize: return "backdrop too large";
    case RejectReason::kBackdropCorrupt: return "backdrop data corrupt";
    case RejectReason::kBackdropNotFinite: return "backdrop not finite";
    case RejectReason::kBackdropStale: return "backdrop stale";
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
  baseTopics();
}

void FrameReceiver::baseTopics() {
  topics_ = {infoTopic_, heartbeatTopic_, statsTopic_};
  if (options_.backdrop) topics_.push_back(topicForBackdrop(options_.stream));
}

double FrameReceiver::estimateBytesPerSecond(const StreamInfoData& info, int layers) {
  // Per layer: its packed lights (6 bytes each) plus a header and topic of ~120 bytes.
  const auto& b = info.layerBoundaries;
  const int k = std::clamp(layers, 0, static_cast<int>(b.size()));
  const double lights = k > 0 ? static_cast<double>(b[static_cast<std::size_t>(k - 1)]) : 0.0;
  const double perFrame = lights * static_cast<double>(kBytesPerLightEqual) + 120.0 * k;
  return perFrame * static_cast<double>(info.fps);
}

double FrameReceiver::estimateLevelBytesPerSecond(const StreamInfoData& info, int level) {
  // One message: the level's packed lights (8 bytes each and its extent byte when
  // cell-weighted, 6 when equal) plus a header, SH and topic of ~200 bytes.
  if (level < 0 || static_cast<std::size_t>(level) >= info.levels.size()) return 0.0;
  const double bpl = static_cast<double>(info.levelWeighting == "equal"
                                             ? kBytesPerLightEqual
                                             : kBytesPerLightUnequal + kBytesPerLightExtent);
  const double lights = static_cast<double>(info.levels[static_cast<std::size_t>(level)]);
  return (lights * bpl + 200.0) * static_cast<double>(info.fps);
}

void FrameReceiver::feed(std::string_view topic, std::span<const std::uint8_t> payload,
                         std::uint64_t receiveNs) {
  ++counters_.messages;
  counters_.bytes += topic.size() + payload.size();
  const TopicParts parts = parseTopic(topic);
  if (parts.kind == TopicKind::kBackdrop) {
    // Not light: its bytes stay out of the byte-rate budget's window.
    if (!options_.backdrop) return;
    if (parts.stream != options_.stream) return reject(RejectReason::kUnknownTopic);
    counters_.backdropBytes += topic.size() + payload.size();
    return onBackdrop(payload);
  }
  if (!windowStarted_) {
    windowStarted_ = true;
    windowStartNs_ = receiveNs;
    lastChangeNs_ = receiveNs;
  }
  windowBytes_ += topic.size() + payload.size();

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
    case TopicKind::kLevel:
      onLevel(*parts.level, payload, receiveNs);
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
      statsFresh_ = true;
      ++counters_.stats;
      return;
    }
    case TopicKind::kBackdrop:
    case TopicKind::kOther:
      break;
  }
}

void FrameReceiver::onBackdrop(std::span<const std::uint8_t> payload) {
  EnvironmentRefusal why = EnvironmentRefusal::kNone;
  Result<EnvironmentImageData> image = decodeEnvironment(payload, &why);
  if (!image) {
    switch (why) {
      case EnvironmentRefusal::kOtherMajor: return reject(RejectReason::kOtherMajor);
      case EnvironmentRefusal::kOversize: return reject(RejectReason::kBackdropOversize);
      case EnvironmentRefusal::kCorrupt: return reject(RejectReason::kBackdropCorrupt);
      case EnvironmentRefusal::kNotFinite: return reject(RejectReason::kBackdropNotFinite);
      case EnvironmentRefusal::kNone:
      case EnvironmentRefusal::kMalformed: return reject(RejectReason::kBackdropMalformed);
    }
  }
  if (image->streamId != options_.stream) return reject(RejectReason::kWrongStream);
  // The sticky re-send of the image held is the same picture; an older one is refused.
  if (backdropSeq_ && image->sequence < *backdropSeq_)
    return reject(RejectReason::kBackdropStale);
  if (backdropSeq_ && image->sequence == *backdropSeq_) return;
  backdropSeq_ = image->sequence;
  backdrop_ = std::move(image.value());
  backdropFresh_ = true;
  ++counters_.backdrops;
}

std::optional<EnvironmentImageData> FrameReceiver::takeBackdrop() {
  if (!backdropFresh_ || !backdrop_) return std::nullopt;
  backdropFresh_ = false;
  return backdrop_;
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
  if (sameStream(*info_, decoded.value())) {
    // The periodic repeat, with the levels' latest error estimates: a target error re-chooses
    const bool errorsChanged = info_->levelError != decoded->levelError;
    info_->levelError = std::move(decoded->levelError);
    if (errorsChanged && level_ >= 0 && options_.budget.adaptLevel &&
        options_.budget.targetError > 0.0 && !fixedBudget() &&
        !(options_.budget.bytesPerSecond > 0.0))
      chooseLevel(true);
    return;
  }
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

namespace {

// A level's lights: finite, and no more luminance than the total the level carries.
std::optional<RejectReason> checkLevelLights(const DecodedLayer& level) {
  for (const glm::vec3& c : level.lights.rgb)
    if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.z))
      return RejectReason::kNotFinite;
  const double totalY = luminance(level.totalRgb);
  const double levelY = luminance(level.lights.totalRgb());
  if (!std::isfinite(levelY) || levelY > totalY * (1.0 + kPowerTolerance) + 1e-30)
    return RejectReason::kPowerMismatch;
  return std::nullopt;
}

}  // namespace

bool FrameReceiver::admitSequence(std::uint64_t seq, std::uint64_t receiveNs) {
  if (lastSequence_ && seq > *lastSequence_ &&
      seq - *lastSequence_ >
          allowedAdvance(info_->fps, receiveNs - std::min(receiveNs, lastSequenceNs_))) {
    reject(RejectReason::kSequenceJump);
    return false;
  }
  return true;
}

void FrameReceiver::onLevel(int topicLevel, std::span<const std::uint8_t> payload,
                            std::uint64_t receiveNs) {
  Result<DecodedLayer> level = decodeLayer(payload);
  if (!level) return reject(decodeFailure(level.error()));
  if (level->meta.streamId != options_.stream) return reject(RejectReason::kWrongStream);
  if (!level->isLevel || level->layer != topicLevel) return reject(RejectReason::kWrongLayer);
  if (!info_) return reject(RejectReason::kNoInfo);
  // A level of another stream light count than StreamInfo's (a restarted server), or of a
  // stream that announced no levels
  if (info_->levels.empty() || level->streamLightCount != info_->lightCount)
    return reject(RejectReason::kInconsistent);
  // A level not taken (a subscription being changed): nothing to do with it
  const bool switching = topicLevel == nextLevel_ && nextLevel_ >= 0;
  if (topicLevel != level_ && !switching) return;
  const std::uint64_t seq = level->meta.sequence;
  if (!admitSequence(seq, receiveNs)) return;
  if (switching) {
    // The level asked for: its first frame newer than those of the current level handed out or
    // held takes over (an older one, or the same frame at the other level, is passed over).
    if ((lastTaken_ && seq <= *lastTaken_) || (pending_ && pending_->meta.sequence > seq)) return;
    if (const std::optional<RejectReason> bad = checkLevelLights(level.value())) return reject(*bad);
    // The current level's frame of the same sequence gives way without counting as replaced;
    // an older one is replaced as usual (below)
    if (pending_ && pending_->meta.sequence == seq) pending_.reset();
    const std::string why = std::move(nextWhy_);
    std::optional<ReceivedFrame> held = std::move(pending_);
    setLevel(nextLevel_);
    pending_ = std::move(held);
    reason_ = "level " + std::to_string(level_) + " (" + std::to_string(keep_) + " " +
              (info_->levelWeighting.empty() ? std::string() : info_->levelWeighting + " ") +
              "lights): " + why;
  }
  if (lastTaken_ && seq <= *lastTaken_) {
    if (*lastTaken_ - seq < 2) return reject(RejectReason::kStale);
    newSegment("sequence went back from " + std::to_string(*lastTaken_) + " to " +
               std::to_string(seq) + " (restarted stream)");
  }
  if (pending_ && pending_->meta.sequence >= seq)
    return reject(pending_->meta.sequence == seq ? RejectReason::kDuplicate
                                                 : RejectReason::kStale);
  if (!lastSequence_ || seq >= *lastSequence_) {
    lastSequence_ = seq;
    lastSequenceNs_ = receiveNs;
  }
  if (const std::optional<RejectReason> bad = checkLevelLights(level.value())) return reject(*bad);
  complete(seq);
  if (pending_) ++counters_.replaced;
  ReceivedFrame out;
  out.meta = std::move(level->meta);
  out.lightCount = level->lightCount;
  out.layers = 0;
  out.level = topicLevel;
  out.estimatedError = level->layerError.empty() ? 0.0f : level->layerError.front();
  out.segment = segment_;
  out.lights = std::move(level->lights);
  out.extents = std::move(level->extents);
  pending_ = std::move(out);
}

void FrameReceiver::onLayer(int topicLayer, std::span<const std::uint8_t> payload,
                            std::uint64_t receiveNs) {
  Result<DecodedLayer> layer = decodeLayer(payload);
  if (!layer) return reject(decodeFailure(layer.error()));
  if (layer->meta.streamId != options_.stream) return reject(RejectReason::kWrongStream);
  if (layer->isLevel || layer->layer != topicLayer) return reject(RejectReason::kWrongLayer);
  if (!info_) return reject(RejectReason::kNoInfo);
  // A frame of another light count than StreamInfo's: a restarted server whose new StreamInfo
  // has not arrived yet (it comes from the cache on reconnection, and every second).
  if (layer->lightCount != info_->lightCount || info_->layerBoundaries.empty())
    return reject(RejectReason::kInconsistent);
  const std::uint64_t seq = layer->meta.sequence;
  if (!admitSequence(seq, receiveNs)) return;
  if (topicLayer == 0 && level_ < 0 && options_.budget.targetError > 0.0 && !fixedBudget() &&
      !(options_.budget.bytesPerSecond > 0.0))
    retargetLayers(layer->layerError, receiveNs);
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
  complete(frame->meta.sequence);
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

void FrameReceiver::complete(std::uint64_t seq) {
  if (lastComplete_ && seq > *lastComplete_ + 1) counters_.lostFrames += seq - *lastComplete_ - 1;
  if (!lastComplete_ || seq > *lastComplete_) lastComplete_ = seq;
}

void FrameReceiver::newSegment(std::string why) {
  ++segment_;
  ++counters_.segments;
  assembler_.reset();
  pending_.reset();
  lastTaken_.reset();
  lastComplete_.reset();
  lastSequence_.reset();
  // A restarted server's images start at sequence 0 again: the next one is taken, whatever
  // its number (the one held stays on screen until then).
  backdropSeq_.reset();
  events_.push_back("segment " + std::to_string(segment_) + ": " + std::move(why));
}

void FrameReceiver::setLayers(int layers) {
  layers_ = layers;
  level_ = -1;
  nextLevel_ = -1;
  baseTopics();
  for (int k = 0; k < layers_; ++k) topics_.push_back(topicForLayer(options_.stream, k));
}

bool FrameReceiver::requestLevel(int level, std::string why) {
  if (!info_ || level_ < 0 || level < 0 || static_cast<std::size_t>(level) >= info_->levels.size())
    return false;
  nextLevel_ = level == level_ ? -1 : level;
  nextWhy_ = std::move(why);
  baseTopics();
  topics_.push_back(topicForLevel(options_.stream, level_));
  if (nextLevel_ >= 0) topics_.push_back(topicForLevel(options_.stream, nextLevel_));
  return true;
}

void FrameReceiver::setLevel(int level) {
  if (level != level_) pending_.reset();  // a frame of the other level is not handed out
  nextLevel_ = -1;                         // a switch asked for is over
  layers_ = 0;
  level_ = level;
  baseTopics();
  topics_.push_back(topicForLevel(options_.stream, level));
  keep_ = info_->levels[static_cast<std::size_t>(level)];
}

namespace {

std::string formatError(double e) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", e);
  return buf;
}

}  // namespace

void FrameReceiver::chooseLevel(bool rechoose) {
  const std::vector<std::size_t>& n = info_->levels;
  const int count = static_cast<int>(n.size());
  const ReceiverBudget& want = options_.budget;
  int level = count - 1;
  std::string why = "every light the stream has";
  if (want.lights > 0) {
    level = 0;
    while (level + 1 < count && n[static_cast<std::size_t>(level + 1)] <= want.lights) ++level;
    why = n[static_cast<std::size_t>(level)] <= want.lights
              ? "the largest level within " + std::to_string(want.lights) + " lights"
              : "the smallest level (more than " + std::to_string(want.lights) + " lights)";
  } else if (want.level >= 0) {
    level = want.level;  // choose() refused a level the stream lacks
    why = "level " + std::to_string(want.level) + " asked for";
  } else if (want.bytesPerSecond > 0.0) {
    level = 0;  // at least the smallest level, whatever the budget
    while (level + 1 < count &&
           estimateLevelBytesPerSecond(*info_, level + 1) <= want.bytesPerSecond)
      ++level;
    why = "estimated " + formatError(estimateLevelBytesPerSecond(*info_, level)) +
          " bytes/s within " + formatError(want.bytesPerSecond);
  } else if (want.targetError > 0.0) {
    const std::vector<float>& e = info_->levelError;
    if (e.size() != n.size()) {
      why = "the largest level until the server's error estimates arrive";
    } else {
      level = 0;
      while (level + 1 < count && e[static_cast<std::size_t>(level)] > want.targetError) ++level;
      // Re-chosen on newer estimates: down to a smaller level only with a margin (its error at
      // most kTargetDownMargin of the target), so estimates near the target do not flap
      if (rechoose && level < level_ && level_ < count) {
        int down = 0;
        while (down + 1 < count &&
               e[static_cast<std::size_t>(down)] > kTargetDownMargin * want.targetError)
          ++down;
        level = std::min(down, level_);
      }
      const double got = e[static_cast<std::size_t>(level)];
      why = "estimated error " + formatError(got) + (got <= want.targetError ? " <= " : " > ") +
            "target " + formatError(want.targetError) +
            (got <= want.targetError ? ", the smallest level that reaches it"
                                     : " (no level reaches it: the largest)");
    }
  }
  setLevel(level);
  reason_ = "level " + std::to_string(level) + " (" +
            std::to_string(n[static_cast<std::size_t>(level)]) + " " +
            (info_->levelWeighting.empty() ? std::string() : info_->levelWeighting + " ") +
            "lights): " + why;
}

bool FrameReceiver::fixedBudget() const {
  const ReceiverBudget& b = options_.budget;
  return b.lights > 0 || b.level >= 0 || b.layers > 0;
}

void FrameReceiver::choose() {
  const ReceiverBudget& want = options_.budget;
  const bool haveLayers = !info_->layerBoundaries.empty();
  const bool haveLevels = !info_->levels.empty();
  std::string note;
  refusal_.clear();
  if (want.lights == 0 && want.level >= 0) {
    // One level asked for by number: the stream has it, or nothing is taken (never another)
    const std::size_t count = info_->levels.size();
    if (static_cast<std::size_t>(want.level) >= count) {
      refusal_ = "level " + std::to_string(want.level) + " asked for, but the stream has " +
                 (count == 0 ? "no light levels (" + std::to_string(info_->layerBoundaries.size()) +
                                   " equal-power layers)"
                             : "levels 0.." + std::to_string(count - 1));
      layers_ = 0;
      level_ = -1;
      nextLevel_ = -1;
      keep_ = 0;
      pending_.reset();
      baseTopics();
      reason_ = "nothing: " + refusal_;
      return;
    }
    chooseLevel();
    return;
  }
  if (haveLevels && (want.weights == StreamWeights::Cells || !haveLayers)) {
    chooseLevel();
    if (want.weights != StreamWeights::Cells)
      reason_ += " (the stream has levels only)";
    return;
  }
  if (want.weights == StreamWeights::Cells) note = " (the stream has no levels)";
  const auto& b = info_->layerBoundaries;
  const int count = static_cast<int>(b.size());
  int layers = count;
  std::string why = "every layer";
  retargeted_ = false;
  if (want.lights > 0) {
    layers = layersForLights(info_->lightCount, want.lights);
    why = "the fewest layers that cover " + std::to_string(want.lights) + " lights";
  } else if (want.layers > 0) {
    layers = std::min(want.layers, count);
    why = std::to_string(want.layers) + " layers asked for";
  } else if (want.bytesPerSecond > 0.0) {
    layers = std::min(1, count);  // at least the first layer, whatever the budget
    while (layers < count && estimateBytesPerSecond(*info_, layers + 1) <= want.bytesPerSecond)
      ++layers;
    why = "estimated " + formatError(estimateBytesPerSecond(*info_, layers)) +
          " bytes/s within " + formatError(want.bytesPerSecond);
  } else if (want.targetError > 0.0) {
    layers = std::min(1, count);  // layer 0 carries every prefix's error: chosen on it
    why = "layer 0 until a frame's error estimates arrive";
  }
  setLayers(layers);
  keep_ = want.lights > 0 ? std::min(want.lights, info_->lightCount)
                          : (layers > 0 ? b[static_cast<std::size_t>(layers - 1)] : 0);
  reason_ = std::to_string(layers) + " layers (" + std::to_string(keep_) + " lights): " + why +
            note;
}

void FrameReceiver::retargetLayers(const std::vector<float>& layerError,
                                   std::uint64_t receiveNs) {
  const auto& b = info_->layerBoundaries;
  const int count = static_cast<int>(b.size());
  if (layerError.size() != b.size() || count == 0) return;
  const double target = options_.budget.targetError;
  int layers = 1;
  while (layers < count && layerError[static_cast<std::size_t>(layers - 1)] > target) ++layers;
  const double got = layerError[static_cast<std::size_t>(layers - 1)];
  const auto why = [&] {
    return std::to_string(layers) + " layers (" +
           std::to_string(b[static_cast<std::size_t>(layers - 1)]) + " lights): estimated error " +
           formatError(got) + (got <= target ? " <= " : " > ") + "target " + formatError(target) +
           (got <= target ? ", the fewest layers that reach it" : " (no prefix reaches it)");
  };
  if (layers == layers_) {
    if (!retargeted_) reason_ = why();
    retargeted_ = true;
    return;
  }
  // The first frame's errors decide at once; later changes at most once per two rate windows
  const double windowNs = 1e9 * options_.rateWindowSeconds;
  if (retargeted_ && static_cast<double>(receiveNs - lastChangeNs_) < 2.0 * windowNs) return;
  retargeted_ = true;
  lastChangeNs_ = receiveNs;
  setLayers(layers);
  keep_ = b[static_cast<std::size_t>(layers - 1)];
  reason_ = why();
  // The frame held so far was assembled for the other layer count
  assembler_.reset();
  pending_.reset();
}

std::optional<StatsData> FrameReceiver::takeStats() {
  if (!statsFresh_) return std::nullopt;
  statsFresh_ = false;
  return stats_;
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
  if (!(budget > 0.0) || !info_ || fixedBudget() || !refusal_.empty()) return;
  if (static_cast<double>(nowNs - lastChangeNs_) < 2.0 * windowNs) return;
  if (level_ >= 0) {
    if (!options_.budget.adaptLevel) return;  // the owner moves the level (requestLevel)
    // The same rule for one level: the next smaller or larger one
    const int count = static_cast<int>(info_->levels.size());
    const double more = estimateLevelBytesPerSecond(*info_, level_ + 1);
    const double now = std::max(1.0, estimateLevelBytesPerSecond(*info_, level_));
    if (rate_ > budget && level_ > 0) {
      setLevel(level_ - 1);
    } else if (rate_ < 0.5 * budget && level_ + 1 < count && more <= budget &&
               rate_ * more / now <= budget) {
      setLevel(level_ + 1);
    } else {
      return;
    }
    lastChangeNs_ = nowNs;
    reason_ = "level " + std::to_string(level_) + " (" + std::to_string(keep_) +
              " lights): measured " + formatError(rate_) + " bytes/s against " +
              formatError(budget);
    return;
  }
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
