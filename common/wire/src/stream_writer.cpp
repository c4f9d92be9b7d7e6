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

void StreamWriter::setInfo(const StreamInfoData& info) {
  const std::uint64_t offset = info_.wallClockOffsetNs;
  const std::size_t n = info_.lightCount;
  info_ = info;
  info_.wallClockOffsetNs = info.wallClockOffsetNs != 0 ? info.wallClockOffsetNs : offset;
  info_.lightCount = n;
  info_.layerBoundaries = layerBoundaries(n);
  infoTopic_ = topicForInfo(info_.streamId);
  heartbeatTopic_ = topicForHeartbeat(info_.streamId);
  statsTopic_ = topicForStats(info_.streamId);
  infoDue_ = true;
}

bool StreamWriter::writeInfo() {
  const std::uint64_t t = now();
  lastInfoNs_ = t;
  infoDue_ = false;
  return put(infoTopic_, encodeStreamInfo(info_), t);
}

Status StreamWriter::writeFrame(const LightSet& lights, std::uint64_t captureTimeNs) {
  if (!validStreamId(info_.streamId))
    return Error{"stream id '" + info_.streamId + "': use letters, digits, '_', '.', '-'"};
  if (lights.size() != info_.lightCount || info_.layerBoundaries.empty()) {
    info_.lightCount = lights.size();
    info_.layerBoundaries = layerBoundaries(lights.size());
    infoDue_ = true;
  }
  FrameMeta meta;
  meta.streamId = info_.streamId;
  meta.sequence = counters_.frames;
  meta.captureTimeNs = captureTimeNs;
  meta.publishTimeNs = now();  // the schema's clock: the capture host's monotonic one
  meta.fps = info_.fps;
  meta.filter = info_.filter;
  meta.filterDelayMs = filterDelayMs_;
  meta.encoding = options_.encoding;
  Result<std::vector<EncodedLayer>> layers = encodeFrame(lights, meta);
  if (!layers) return Error{"frame " + std::to_string(meta.sequence) + ": " + layers.error()};
  const std::uint64_t t = meta.publishTimeNs;
  if (infoDue_ || (options_.infoIntervalNs > 0 && t - lastInfoNs_ >= options_.infoIntervalNs))
    writeInfo();
  for (const EncodedLayer& layer : layers.value()) put(layer.topic, layer.bytes, t);
  ++counters_.frames;
  heartbeat();
  return {};
}

bool StreamWriter::heartbeat() {
  const std::uint64_t t = now();
  const std::uint64_t last = counters_.frames > 0 ? counters_.frames - 1 : 0;
  return put(heartbeatTopic_, encodeHeartbeat({info_.streamId, last, t}), t);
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
