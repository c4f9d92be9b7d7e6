// Recorder: see recorder.h.
#include "ls/record/recorder.h"

#include <memory>
#include <optional>
#include <system_error>

#include <spdlog/spdlog.h>

#include "ls/record/mcap.h"
#include "ls/record/take.h"
#include "ls/wire/frame.h"
#include "ls/wire/stream_writer.h"
#include "ls/wire/topic.h"

namespace ls::record {

Result<Recorder> Recorder::make(RecorderOptions options) {
  if (!wire::validStreamId(options.stream)) {
    return makeError(ErrorCode::kInvalidArgument, "--stream '" + options.stream + "': invalid id");
  }
  if (options.splitMb < 0.0) return makeError(ErrorCode::kInvalidArgument, "--split-mb must be >= 0");
  if (options.durationS < 0.0) return makeError(ErrorCode::kInvalidArgument, "--duration must be >= 0");
  if (options.layers >= 0 && options.level >= 0) {
    return makeError(ErrorCode::kInvalidArgument, "give --layers or --level, not both");
  }
  return Recorder(std::move(options));
}

std::vector<std::string> Recorder::topics() const {
  const RecorderOptions& o = options_;
  if (o.layers < 0 && o.level < 0) return {wire::topicForStream(o.stream)};  // every topic
  std::vector<std::string> topics = {wire::topicForInfo(o.stream), wire::topicForHeartbeat(o.stream),
                                     wire::topicForStats(o.stream)};
  for (int k = 0; k <= o.layers; ++k) topics.push_back(wire::topicForLayer(o.stream, k));
  if (o.level >= 0) topics.push_back(wire::topicForLevel(o.stream, o.level));
  return topics;
}

std::filesystem::path Recorder::partPath(const std::filesystem::path& out, int part) {
  std::filesystem::path stem = out;
  stem.replace_extension();
  return fmt::format("{}-{:03d}{}", stem.string(), part,
                     out.has_extension() ? out.extension().string() : "");
}

Result<RecordReport> Recorder::run(const RecorderHooks& hooks, const std::atomic<bool>& stop) {
  const RecorderOptions& o = options_;
  McapWriterOptions wo;
  wo.zstd = o.zstd;
  wo.chunkIntervalNs = o.chunkIntervalNs;
  wo.library = o.library;
  int part = 0;
  std::filesystem::path path = o.splitMb > 0.0 ? partPath(o.out, part) : o.out;
  auto openPart = [&](const std::filesystem::path& p) -> Result<std::unique_ptr<McapWriter>> {
    Result<std::unique_ptr<McapWriter>> made = McapWriter::open(p, wo);
    if (!made) return made.status();
    made.value()->setRecorderInfo("source", o.source);
    made.value()->setRecorderInfo("part", std::to_string(part));
    return made;
  };
  Result<std::unique_ptr<McapWriter>> first = openPart(path);
  if (!first) return first.status();
  std::unique_ptr<McapWriter> w = std::move(first.value());
  if (hooks.onOpen) hooks.onOpen(path);
  spdlog::info("recording {} (stream '{}', {}) to {}", o.source, o.stream,
               o.level >= 0    ? fmt::format("level {}", o.level)
               : o.layers < 0 ? std::string("every topic")
                              : fmt::format("layers 0..{}", o.layers),
               path.string());
  const auto splitBytes = static_cast<std::uint64_t>(o.splitMb * 1e6);
  std::string lastInfoTopic, lastInfo;  // each part starts with the stream's StreamInfo
  const std::uint64_t start = wire::monotonicNowNs();
  const auto durationNs = static_cast<std::uint64_t>(o.durationS * 1e9);
  std::uint64_t lastLost = 0;
  RecordReport report;
  auto finish = [&]() -> Status {
    const McapWriterCounters c = w->counters();
    if (Status st = w->close(); !st) return st;
    report.parts.push_back({path, c.messages, c.frames, c.framesLost, c.segments,
                            w->counters().chunks, w->counters().fileBytes});
    report.messages += c.messages;
    report.frames += c.frames;
    report.framesLost += c.framesLost;
    report.segments += c.segments;
    spdlog::info("recorded {} messages ({} frames, {} lost, {} segments) in {} chunks, {} to {}",
                 c.messages, c.frames, c.framesLost, c.segments, w->counters().chunks,
                 formatBytes(w->counters().fileBytes), path.string());
    return Status();
  };
  IncomingMessage m;
  while (!stop.load() && !w->failed()) {
    const std::uint64_t now = wire::monotonicNowNs();
    if (durationNs > 0 && now - start >= durationNs) break;
    if (hooks.receive && hooks.receive(std::chrono::milliseconds(50), m)) {
      if (wire::parseTopic(m.topic).kind == wire::TopicKind::kInfo) {
        lastInfoTopic = m.topic;
        lastInfo.assign(m.payload.begin(), m.payload.end());
      }
      w->write(m.topic, m.payload, wire::monotonicNowNs());
    }
    w->tick(wire::monotonicNowNs());
    if (hooks.onLoop) hooks.onLoop();
    if (w->counters().framesLost != lastLost) {
      spdlog::warn("{}: {} frames lost so far (sequence gaps)", path.string(), w->counters().framesLost);
      lastLost = w->counters().framesLost;
    }
    if (splitBytes > 0 && w->counters().fileBytes >= splitBytes) {
      if (Status st = finish(); !st) return makeError(st.code(), st.error());
      path = partPath(o.out, ++part);
      Result<std::unique_ptr<McapWriter>> next = openPart(path);
      if (!next) return next.status();
      w = std::move(next.value());
      if (hooks.onOpen) hooks.onOpen(path);
      lastLost = 0;
      if (!lastInfoTopic.empty()) w->write(lastInfoTopic, wire::bytesOf(lastInfo), wire::monotonicNowNs());
    }
  }
  if (hooks.onStopping) hooks.onStopping();
  const bool failed = w->failed();
  if (Status st = finish(); !st) return makeError(st.code(), st.error());
  if (part > 0) {
    spdlog::info("{} parts: {} messages, {} frames, {} lost, {} segments", part + 1,
                 report.messages, report.frames, report.framesLost, report.segments);
  }
  const double seconds = static_cast<double>(wire::monotonicNowNs() - start) * 1e-9;
  if (report.messages == 0 && !failed) {
    // Nothing came: an empty take would read as a recording; it is removed.
    std::error_code ec;
    std::filesystem::remove(path, ec);
    return makeError(ErrorCode::kEmpty,
                     fmt::format("no message from {} (stream '{}') in {:.1f} s: nothing recorded, "
                                 "{} removed (is a server or relay there?)",
                                 o.source, o.stream, seconds, path.string()));
  }
  if (report.frames == 0 && !failed) {
    return makeError(ErrorCode::kEmpty,
                     fmt::format("no frame from {} (stream '{}') in {:.1f} s: {} messages without a "
                                 "frame kept in {}",
                                 o.source, o.stream, seconds, report.messages, path.string()));
  }
  return report;
}

}  // namespace ls::record
