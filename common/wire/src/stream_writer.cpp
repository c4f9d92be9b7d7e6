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
  info_.lightCount = n;
  info_.layerBoundaries = options_.layers ? layerBoundaries(n) : std::vector<std::size_t>{};
  info_.levels = options_.levels ? layerBoundaries(n) : std::vector<std::size_t>{};
  info_.levelWeighting = options_.levels ? options_.levelWeighting : std::string();
  if (info_.levelError.size() != info_.levels.size()) info_.levelError.clear();
}

void StreamWriter::setInfo(const StreamInfoData& info) {
  const std::uint64_t offset = info_.wallClockOffsetNs;
  const std::size_t n = info_.lightCount;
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
  return write(lights, nullptr, nullptr, captureTimeNs);
}

Status StreamWriter::writeFrame(const FrameLights& frame) {
  return write(frame.lights, options_.levels ? &frame.levels : nullptr, &frame.sh,
               frame.captureTimeNs);
}

// The per-frame path reuses the writer's storage (the encoder, its messages, the level lists
// and errors, the frame's meta): once warmed up to a stream's sizes it allocates nothing.
Status StreamWriter::write(const LightSet& lights, const std::vector<LightLevel>* levels,
                           const ShCoefficients* sh, std::uint64_t captureTimeNs) {
  if (!validStreamId(info_.streamId))
    return Error{"stream id '" + info_.streamId + "': use letters, digits, '_', '.', '-'"};
  if (endsFor_ != lights.size() || ends_.empty()) {
    ends_ = layerBoundaries(lights.size());
    endsFor_ = lights.size();
  }
  const std::vector<std::size_t>& ends = ends_;
  if (levels) {
    bool match = levels->size() == ends.size();
    for (std::size_t k = 0; match && k < ends.size(); ++k)
      match = (*levels)[k].count == ends[k] && (*levels)[k].lights.size() == ends[k];
    if (!match)
      return Error{"frame " + std::to_string(counters_.frames) + ": " +
                   std::to_string(levels->size()) + " levels do not match the " +
                   std::to_string(ends.size()) + " level counts of " +
                   std::to_string(lights.size()) + " lights"};
  }
  const bool layers = options_.layers || !levels;
  if (lights.size() != info_.lightCount || (info_.layerBoundaries.empty() && layers) ||
      (info_.levels.empty() && levels)) {
    describeLists(lights.size());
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
    levelLists_.resize(levels->size());
    for (std::size_t k = 0; k < levels->size(); ++k) levelLists_[k] = &(*levels)[k].lights;
    levelErrors(levelLists_, levelErrors_);
    const std::vector<float>& errors = levelErrors_;
    // Levels carry their own power: the Equal / Unequal choice is made per level
    if (levelMessages_.size() < levels->size()) levelMessages_.resize(levels->size());
    for (std::size_t k = 0; k < levels->size(); ++k) {
      if (Status s = encoder_.encodeLevel((*levels)[k].lights, static_cast<int>(k),
                                          lights.size(), errors[k], meta, levelMessages_[k]);
          !s)
        return Error{"frame " + std::to_string(meta.sequence) + ": " + s.error()};
    }
    levelCount = levels->size();
    // The first errors known go out at once (a target-error client chooses on them); later
    // ones with the periodic StreamInfo
    if (info_.levelError.empty()) infoDue_ = true;
    info_.levelError = errors;
  }
  const std::uint64_t t = meta.publishTimeNs;
  if (infoDue_ || (options_.infoIntervalNs > 0 && t - lastInfoNs_ >= options_.infoIntervalNs))
    writeInfo();
  for (std::size_t l = 0; l < layerCount; ++l)
    put(layerMessages_[l].topic, layerMessages_[l].bytes, t);
  for (std::size_t k = 0; k < levelCount; ++k)
    put(levelMessages_[k].topic, levelMessages_[k].bytes, t);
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
