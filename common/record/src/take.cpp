// inspect and export of a take: see take.h.
#include "ls/record/take.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <set>

#include <nlohmann/json.hpp>

#include "ls/wire/frame.h"
#include "ls/wire/frame_receiver.h"
#include "ls/wire/topic.h"

namespace ls::record {
namespace {

std::string fmt(const char* format, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, format, args...);
  return buf;
}

unsigned long long ull(std::uint64_t v) { return static_cast<unsigned long long>(v); }

std::string value(const std::map<std::string, std::string>& m, const char* key,
                  const char* fallback = "") {
  auto it = m.find(key);
  return it == m.end() ? fallback : it->second;
}

Result<std::unique_ptr<McapReader>> openTake(const std::filesystem::path& path) {
  return McapReader::open(path);
}

}  // namespace

std::string formatBytes(std::uint64_t b) {
  if (b >= 10'000'000) return fmt("%.1f MB", static_cast<double>(b) / 1e6);
  if (b >= 10'000) return fmt("%.1f kB", static_cast<double>(b) / 1e3);
  return fmt("%llu B", ull(b));
}

Result<TakeSummary> inspectTake(const std::filesystem::path& path, InspectOptions options) {
  Result<std::unique_ptr<McapReader>> opened = openTake(path);
  if (!opened) return opened.status();
  McapReader& reader = *opened.value();
  TakeSummary s;
  s.path = path.string();
  s.fileBytes = reader.fileSize();
  s.library = reader.library();
  s.hasSummary = reader.hasSummary();
  s.scanned = !(options.quick && reader.hasSummary() && reader.statistics());
  std::uint64_t first = 0, last = 0;
  std::set<int> layers, levels;
  StreamTracker tracker;
  McapReadResult res;
  if (s.scanned) {
    res = reader.read([&](const McapMessageView& m) {
      if (s.messages == 0) first = last = m.logTimeNs;
      first = std::min(first, m.logTimeNs);
      last = std::max(last, m.logTimeNs);
      ++s.messages;
      TakeTopic& t = s.topics[m.channel->topic];
      ++t.messages;
      t.bytes += m.data.size();
      const wire::TopicParts parts = wire::parseTopic(m.channel->topic);
      if (parts.layer) layers.insert(*parts.layer);
      if (parts.level) levels.insert(*parts.level);
      if (tracker.feed(m.channel->topic, m.data) && parts.kind == wire::TopicKind::kInfo &&
          s.streams.size() < 1000) {
        if (Result<wire::StreamInfoData> info = wire::decodeStreamInfo(m.data)) {
          s.streams.push_back({info->streamId, info->source, info->levelWeighting, info->method,
                               info->lightCount, info->layerBoundaries.size(),
                               info->levels.size(), static_cast<double>(info->fps)});
        }
      }
      return true;
    });
    s.frames = tracker.frames();
    s.sequenceGaps = tracker.gaps();
    s.framesMissing = tracker.framesLost();
    s.staleResends = tracker.stale();
    s.complete = res.complete;
    s.chunks = res.chunks + res.badChunks;
    s.badChunks = res.badChunks;
  } else {
    const McapStatistics& st = *reader.statistics();
    first = st.messageStartTime;
    last = st.messageEndTime;
    s.messages = st.messageCount;
    for (const auto& [id, n] : st.channelMessageCounts) {
      auto it = reader.channels().find(id);
      if (it == reader.channels().end()) continue;
      s.topics[it->second.topic].messages = n;
      const wire::TopicParts parts = wire::parseTopic(it->second.topic);
      if (parts.layer) layers.insert(*parts.layer);
      if (parts.level) levels.insert(*parts.level);
    }
    s.complete = true;
    s.chunks = reader.chunkIndexes().size();
  }
  for (const McapIssue& i : reader.openIssues()) s.issues.push_back(i.message);
  for (const McapIssue& i : res.issues) s.issues.push_back(i.message);
  if (s.messages == 0) {
    return makeError(ErrorCode::kEmpty,
                     s.path + ": nothing to inspect: no message in " + formatBytes(s.fileBytes) +
                         (s.issues.empty() ? "" : " (" + s.issues.front() + ")"));
  }
  for (const McapMetadata& md : reader.metadata()) {
    if (md.name == "lightstream.recorder") s.recorder = md.values;
    if (md.name == "lightstream.segment") s.segments.push_back(md.values);
  }
  if (!s.scanned) {
    // Frames: the recorder's own count; without its record, the layer-0 messages (a take of
    // levels only, or of one level, counts its lowest level).
    if (s.recorder && s.recorder->contains("frames")) {
      s.frames = std::strtoull(value(*s.recorder, "frames").c_str(), nullptr, 10);
    } else {
      const std::optional<int> frameLevel =
          layers.count(0) || levels.empty() ? std::nullopt : std::optional<int>(*levels.begin());
      for (const auto& [topic, t] : s.topics) {
        const wire::TopicParts parts = wire::parseTopic(topic);
        if ((!frameLevel && parts.layer == 0) || (frameLevel && parts.level == frameLevel))
          s.frames += t.messages;
      }
    }
    if (s.recorder) {
      for (auto& [topic, t] : s.topics) {
        auto it = s.recorder->find("bytes:" + topic);
        if (it != s.recorder->end()) t.bytes = std::strtoull(it->second.c_str(), nullptr, 10);
      }
    }
  }
  s.durationS = static_cast<double>(last - first) * 1e-9;
  s.rateHz = s.durationS > 0.0 && s.frames > 1 ? static_cast<double>(s.frames - 1) / s.durationS : 0.0;
  s.layers = layers.size();
  s.levels = levels.size();
  return s;
}

std::string formatSummaryJson(const TakeSummary& s) {
  nlohmann::ordered_json j;
  j["file"] = s.path;
  j["file_bytes"] = s.fileBytes;
  j["library"] = s.library;
  j["summary"] = s.hasSummary;
  j["duration_s"] = s.durationS;
  j["messages"] = s.messages;
  j["frames"] = s.frames;
  j["rate_hz"] = s.rateHz;
  j["layers"] = s.layers;
  j["levels"] = s.levels;
  if (s.scanned) {
    j["sequence_gaps"] = s.sequenceGaps;
    j["frames_missing"] = s.framesMissing;
    j["stale_resends"] = s.staleResends;
    nlohmann::ordered_json streams = nlohmann::ordered_json::array();
    for (const TakeStream& t : s.streams) {
      streams.push_back({{"stream", t.stream},
                         {"source", t.source},
                         {"light_count", t.lightCount},
                         {"layers", t.layers},
                         {"levels", t.levels},
                         {"level_weighting", t.levelWeighting},
                         {"method", t.method},
                         {"fps", t.fps}});
    }
    j["streams"] = streams;
  }
  j["segments"] = s.segments;
  nlohmann::ordered_json per = nlohmann::ordered_json::object();
  for (const auto& [topic, t] : s.topics) per[topic] = {{"messages", t.messages}, {"bytes", t.bytes}};
  j["topics"] = per;
  if (s.recorder) {
    j["recorder"] = {
        {"frames_lost", std::strtoull(value(*s.recorder, "frames_lost").c_str(), nullptr, 10)},
        {"messages_dropped",
         std::strtoull(value(*s.recorder, "messages_dropped").c_str(), nullptr, 10)},
        {"compression", value(*s.recorder, "compression")},
        {"source", value(*s.recorder, "source")}};
  } else {
    j["recorder"] = nullptr;
  }
  nlohmann::ordered_json crc;
  crc["checked"] = s.scanned;
  crc["chunks"] = s.chunks;
  if (s.scanned) {
    crc["bad_chunks"] = s.badChunks;
    crc["issues"] = s.issues;
  }
  j["check"] = crc;
  j["complete"] = s.complete;
  return j.dump(2) + "\n";
}

std::string formatSummaryText(const TakeSummary& s) {
  std::string out;
  out += fmt("%s: %s, %s\n", s.path.c_str(), formatBytes(s.fileBytes).c_str(),
             s.hasSummary ? "closed (summary)" : "no summary (unclosed or truncated)");
  out += fmt("duration %.3f s, %llu messages, %llu frames at %.2f Hz, %zu layers, %zu levels\n",
             s.durationS, ull(s.messages), ull(s.frames), s.rateHz, s.layers, s.levels);
  if (s.scanned) {
    out += fmt("sequence gaps: %llu (%llu frames missing)\n", ull(s.sequenceGaps),
               ull(s.framesMissing));
    if (s.staleResends > 0) {
      out += fmt("stale re-sends: %llu (a late joiner's copies of an older frame, not counted)\n",
                 ull(s.staleResends));
    }
  }
  if (s.recorder) {
    out += fmt("recorder: %s frames lost, %s messages dropped, compression %s\n",
               value(*s.recorder, "frames_lost").c_str(),
               value(*s.recorder, "messages_dropped").c_str(),
               value(*s.recorder, "compression").c_str());
  } else {
    out += "recorder: no closing record (killed or truncated; try recover)\n";
  }
  for (const auto& seg : s.segments) {
    out += fmt("segment %s: %s (%s lights, %s layers, %s levels, %s)\n",
               value(seg, "segment", "?").c_str(), value(seg, "reason").c_str(),
               value(seg, "light_count", "?").c_str(), value(seg, "layers", "?").c_str(),
               value(seg, "levels", "0").c_str(), value(seg, "source").c_str());
  }
  for (const auto& [topic, t] : s.topics) {
    out += fmt("  %-32s %8llu messages %12s\n", topic.c_str(), ull(t.messages),
               formatBytes(t.bytes).c_str());
  }
  if (s.scanned) {
    out += fmt("CRC check: %llu chunks, %llu bad\n", ull(s.chunks), ull(s.badChunks));
    for (const std::string& i : s.issues) out += "  " + i + "\n";
  } else {
    out += fmt("CRC check: skipped (--quick), %llu chunks\n", ull(s.chunks));
  }
  return out;
}

Result<TakeExport> exportTake(const std::filesystem::path& path, const ExportOptions& o) {
  if (o.layers >= 0 && o.level >= 0) {
    return makeError(ErrorCode::kInvalidArgument, "give --layers or --level, not both");
  }
  Result<std::unique_ptr<McapReader>> opened = openTake(path);
  if (!opened) return opened.status();
  McapReader& reader = *opened.value();
  TakeExport e;
  e.stream = o.stream;
  if (e.stream.empty()) {
    (void)reader.read([&](const McapMessageView& m) {
      const wire::TopicParts parts = wire::parseTopic(m.channel->topic);
      if (parts.kind == wire::TopicKind::kOther) return true;
      e.stream = parts.stream;
      return false;
    });
    if (e.stream.empty()) {
      return makeError(ErrorCode::kEmpty, path.string() + ": no lightstream messages");
    }
  }
  wire::FrameReceiverOptions ro;
  ro.stream = e.stream;
  ro.budget.level = o.level;                          // -1: not set
  ro.budget.layers = o.layers >= 0 ? o.layers + 1 : 0;  // layers 0..K
  // Cells by default (the largest level; the layers, said once, for a take without levels);
  // --layers takes the layers.
  ro.budget.weights = o.layers >= 0 ? wire::StreamWeights::Equal : wire::StreamWeights::Cells;
  wire::FrameReceiver receiver(ro);
  StreamTracker tracker;
  const McapReadResult res = reader.read([&](const McapMessageView& m) {
    if (wire::parseTopic(m.channel->topic).stream == e.stream) {
      const std::uint64_t stale = tracker.stale();
      (void)tracker.feed(m.channel->topic, m.data);
      // A late joiner's stale re-send (an older frame's level, after the next frame began) is
      // not a frame of the take: the receiver would hand it out as one.
      if (tracker.stale() != stale) return true;
    }
    receiver.feed(m.channel->topic, m.data, m.logTimeNs);
    while (std::optional<wire::ReceivedFrame> f = receiver.take()) {
      e.frames.push_back({f->meta.sequence, std::move(f->lights), std::move(f->extents)});
    }
    return true;
  });
  for (const McapIssue& i : res.issues) e.issues.push_back(i.message);
  while (std::optional<std::string> ev = receiver.takeEvent()) e.events.push_back(*ev);
  e.takeFrames = tracker.frames();
  e.incomplete = e.takeFrames > e.frames.size() ? e.takeFrames - e.frames.size() : 0;
  e.segments = receiver.stats().segments;
  e.missed = receiver.stats().missedFrames;
  if (receiver.stats().rejectedTotal() > 0) e.rejections = receiver.stats().describeRejections();
  if (e.frames.empty()) {
    return makeError(ErrorCode::kEmpty,
                     path.string() + ": no whole frame of stream '" + e.stream + "' to export (" +
                         std::to_string(e.takeFrames) + " frames in the take" +
                         (e.rejections.empty() ? "" : "; " + e.rejections) + ")");
  }
  return e;
}

}  // namespace ls::record
