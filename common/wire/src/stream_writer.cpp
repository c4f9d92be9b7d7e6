#include "ls/wire/stream_writer.h"

#include <chrono>

namespace ls::wire {

std::uint64_t monotonicNowNs() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

std::uint64_t wallClockOffsetNs() {
  const auto wall = static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::system_clock::now().time_since_epoch())
          .count());
  return wall - monotonicNowNs();
}

StreamWriter::StreamWriter(MessageSink& sink, StreamWriterOptions options)
    : sink_(sink), options_(std::move(options)), info_(options_.info) {
  if (info_.wallClockOffsetNs == 0) info_.wallClockOffsetNs = wallClockOffsetNs();
  if (info_.lightCount > 0) describeLists(info_.lightCount);
  infoTopic_ = topicForInfo(info_.streamId);
  heartbeatTopic_ = topicForHeartbeat(info_.streamId);
  statsTopic_ = topicForStats(info_.streamId);
  backdropTopic_ = topicForBackdrop(info_.streamId);
}

bool StreamWriter::wantsBackdrop() const { return sink_.wants(backdropTopic_); }

Result<EncodedEnvironment> StreamWriter::writeBackdrop(const PolarMap& map,
                                                       std::uint64_t captureTimeNs,
                                                       const EnvironmentEncodeOptions& options) {
  EnvironmentImageData meta;
  meta.streamId = info_.streamId;
  meta.sequence = counters_.frames;
  meta.captureTimeNs = captureTimeNs;
  Result<EncodedEnvironment> e = encodeEnvironment(map, meta, options);
  if (!e) return e;
  if (put(backdropTopic_, e->message, now())) backdropLive_ = true;
  return e;
}

void StreamWriter::forgetBackdrop() {
  if (!backdropLive_) return;
  sink_.forget(backdropTopic_);
  backdropLive_ = false;
}

std::uint64_t StreamWriter::now() const {
  return options_.clock ? options_.clock() : monotonicNowNs();
}

bool StreamWriter::put(std::string_view topic, std::string_view payload, std::uint64_t t) {
  if (!sink_.write(topic, bytesOf(payload), t)) {
    ++counters_.dropped;
    return false;
  }
  ++counters_.messages;
  counters_.bytes += topic.size() + payload.size();
  return true;
}

// Which lists the stream has, for a frame of n lights (StreamInfo's layers and levels).
void StreamWriter::describeLists(std::size_t n) {
  if (n != info_.lightCount || layerTopics_.empty()) {
    const std::size_t lists = layerBoundaries(n).size();
    layerTopics_.clear();
    levelTopics_.clear();
    for (std::size_t k = 0; k < lists; ++k) {
      layerTopics_.push_back(topicForLayer(info_.streamId, static_cast<int>(k)));
      levelTopics_.push_back(topicForLevel(info_.streamId, static_cast<int>(k)));
    }
    layerLive_.assign(lists, 0);
    levelLive_.assign(lists, 0);
  }
  info_.lightCount = n;
  info_.layerBoundaries = options_.layers ? layerBoundaries(n) : std::vector<std::size_t>{};
  info_.levels = options_.levels ? layerBoundaries(n) : std::vector<std::size_t>{};
  info_.levelWeighting = options_.levels ? options_.levelWeighting : std::string();
  if (info_.levelError.size() != info_.levels.size()) info_.levelError.clear();
}

bool StreamWriter::wantsLayers() const {
  for (const std::string& t : layerTopics_)
    if (sink_.wants(t)) return true;
  return layerTopics_.empty();
}

bool StreamWriter::wantsLevel(std::size_t k) const {
  return k >= levelTopics_.size() || sink_.wants(levelTopics_[k]);
}

// Lists written before and not now: the sink drops their last values (a late joiner must not
// be handed a frame from when they were last computed).
void StreamWriter::forgetUntaken(bool layers, const FrameLights* frame) {
  for (std::size_t k = 0; k < layerLive_.size(); ++k) {
    if (layerLive_[k] && !layers) sink_.forget(layerTopics_[k]);
    layerLive_[k] = layers;
  }
  for (std::size_t k = 0; k < levelLive_.size(); ++k) {
    const bool on = frame && options_.levels && k < frame->levels.size() && frame->levels[k].computed;
    if (levelLive_[k] && !on) sink_.forget(levelTopics_[k]);
    levelLive_[k] = on;
  }
}

void StreamWriter::setInfo(const StreamInfoData& info) {
  const std::uint64_t offset = info_.wallClockOffsetNs;
  const std::size_t n = info_.lightCount;
  layerTopics_.clear();  // the stream id may change: topics anew
  const std::vector<float> errors = info_.levelError;
  info_ = info;
  info_.wallClockOffsetNs = info.wallClockOffsetNs != 0 ? info.wallClockOffsetNs : offset;
  info_.levelError = errors;
  describeLists(n);
  infoTopic_ = topicForInfo(info_.streamId);
  heartbeatTopic_ = topicForHeartbeat(info_.streamId);
  statsTopic_ = topicForStats(info_.streamId);
  infoDue_ = true;
}

bool StreamWriter::writeInfo() {
  const std::uint64_t t = now();
  lastInfoNs_ = t;
  infoDue_ = false;
  return put(infoTopic_, encoder_.encodeStreamInfo(info_), t);
}

Status StreamWriter::writeFrame(const LightSet& lights, std::uint64_t captureTimeNs) {
  return write(lights, nullptr, nullptr, captureTimeNs, nullptr);
}

Status StreamWriter::writeFrame(const FrameLights& frame) {
  return write(frame.lights, options_.levels ? &frame.levels : nullptr, &frame.sh,
               frame.captureTimeNs, &frame);
}

// The per-frame path reuses the writer's storage (the encoder, its messages, the level lists
// and errors, the frame's meta): once warmed up to a stream's sizes it allocates nothing.
Status StreamWriter::write(const LightSet& lights, const std::vector<LightLevel>* levels,
                           const ShCoefficients* sh, std::uint64_t captureTimeNs,
                           const FrameLights* frame) {
  if (!validStreamId(info_.streamId))
    return Error{"stream id '" + info_.streamId + "': use letters, digits, '_', '.', '-'"};
  // N: the progressive list's size, or where the frame did not compute it, its largest level's
  // (the levels are layerBoundaries(N), the last one N itself).
  const std::size_t n = frame && !frame->lightsComputed && levels && !levels->empty()
                            ? levels->back().count
                            : lights.size();
  if (endsFor_ != n || ends_.empty()) {
    ends_ = layerBoundaries(n);
    endsFor_ = n;
  }
  const std::vector<std::size_t>& ends = ends_;
  if (levels) {
    bool match = levels->size() == ends.size();
    for (std::size_t k = 0; match && k < ends.size(); ++k)
      match = (*levels)[k].count == ends[k] &&
              (!(*levels)[k].computed || (*levels)[k].lights.size() == ends[k]);
    if (!match)
      return Error{"frame " + std::to_string(counters_.frames) + ": " +
                   std::to_string(levels->size()) + " levels do not match the " +
                   std::to_string(ends.size()) + " level counts of " +
                   std::to_string(n) + " lights"};
  }
  const bool layers = (options_.layers || !levels) && (!frame || frame->lightsComputed);
  if (n != info_.lightCount || (info_.layerBoundaries.empty() && layers) ||
      (info_.levels.empty() && levels) || layerTopics_.empty()) {
    describeLists(n);
    if (!levels) {
      info_.layerBoundaries = ends;
      info_.levels.clear();
      info_.levelWeighting.clear();
    }
    infoDue_ = true;
  }
  FrameMeta& meta = meta_;
  meta.streamId = info_.streamId;
  meta.sequence = counters_.frames;
  meta.captureTimeNs = captureTimeNs;
  meta.publishTimeNs = now();  // the schema's clock: the capture host's monotonic one
  meta.fps = info_.fps;
  meta.filter = info_.filter;
  meta.filterDelayMs = filterDelayMs_;
  meta.encoding = options_.encoding;
  if (sh) meta.sh = *sh;
  else meta.sh.reset();
  std::size_t layerCount = 0;
  if (layers) {
    if (Status s = encoder_.encodeFrame(lights, meta, layerMessages_); !s)
      return Error{"frame " + std::to_string(meta.sequence) + ": " + s.error()};
    layerCount = layerMessages_.size();
  }
  std::size_t levelCount = 0;
  if (levels) {
    // The errors are estimated against the largest level: renewed from frames that computed
    // every level, else the last ones known (0 before any).
    bool every = true;
    for (const LightLevel& l : *levels) every = every && l.computed;
    if (every) {
      levelLists_.resize(levels->size());
      for (std::size_t k = 0; k < levels->size(); ++k) levelLists_[k] = &(*levels)[k].lights;
      levelErrors(levelLists_, levelErrors_);
    }
    levelErrors_.resize(levels->size(), 0.0f);
    const std::vector<float>& errors = levelErrors_;
    // Levels carry their own power: the Equal / Unequal choice is made per level
    if (levelMessages_.size() < levels->size()) levelMessages_.resize(levels->size());
    for (std::size_t k = 0; k < levels->size(); ++k) {
      const LightLevel& level = (*levels)[k];
      if (!level.computed) continue;
      // The level's extents (cell levels) travel with it; equal levels have none
      const std::span<const float> extents =
          level.extent.size() == level.lights.size() ? std::span<const float>(level.extent)
                                                     : std::span<const float>();
      if (Status s = encoder_.encodeLevel(level.lights, static_cast<int>(k), n, errors[k], meta,
                                          levelMessages_[k], extents);
          !s)
        return Error{"frame " + std::to_string(meta.sequence) + ": " + s.error()};
    }
    levelCount = levels->size();
    // The first errors known go out at once (a target-error client chooses on them); later
    // ones with the periodic StreamInfo
    if (every) {
      if (info_.levelError.empty()) infoDue_ = true;
      info_.levelError = errors;
    }
  }
  forgetUntaken(layers, frame);
  const std::uint64_t t = meta.publishTimeNs;
  if (infoDue_ || (options_.infoIntervalNs > 0 && t - lastInfoNs_ >= options_.infoIntervalNs))
    writeInfo();
  for (std::size_t l = 0; l < layerCount; ++l)
    put(layerMessages_[l].topic, layerMessages_[l].bytes, t);
  for (std::size_t k = 0; k < levelCount; ++k)
    if ((*levels)[k].computed) put(levelMessages_[k].topic, levelMessages_[k].bytes, t);
  ++counters_.frames;
  heartbeat();
  return {};
}

bool StreamWriter::heartbeat() {
  const std::uint64_t t = now();
  const std::uint64_t last = counters_.frames > 0 ? counters_.frames - 1 : 0;
  return put(heartbeatTopic_, encoder_.encodeHeartbeat(info_.streamId, last, t), t);
}

bool StreamWriter::writeStats(StatsData stats) {
  const std::uint64_t t = now();
  stats.streamId = info_.streamId;
  stats.sequence = counters_.frames > 0 ? counters_.frames - 1 : 0;
  stats.publishTimeNs = t;
  stats.framesPublished = counters_.frames;
  stats.bytesPublished = counters_.bytes;
  stats.messagesDropped = counters_.dropped;
  return put(statsTopic_, encodeStats(stats), t);
}

}  // namespace ls::wire
