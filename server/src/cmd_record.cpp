// Recordings (MCAP, common/record): record a stream from the network, play a take back as a
// live stream, inspect it, export its frames as the sample command's sequence JSON, and recover
// a truncated or unclosed file.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "net_cli.h"
#include "ls/io/light_json.h"
#include "ls/net/context.h"
#include "ls/net/publisher.h"
#include "ls/net/subscriber.h"
#include "ls/record/mcap.h"
#include "ls/sysd/notifier.h"
#include "ls/wire/frame.h"
#include "ls/wire/frame_receiver.h"
#include "ls/wire/stream_writer.h"
#include "ls/wire/topic.h"

namespace ls::cli {
namespace {

// SIGINT / SIGTERM: main installs the handler before start-up (cli_common.h); record and play
// poll it and close their files / sockets cleanly.
std::atomic<bool>& gStop = stopRequested();

std::string fmtBytes(std::uint64_t b) {
  if (b >= 10'000'000) return fmt::format("{:.1f} MB", static_cast<double>(b) / 1e6);
  if (b >= 10'000) return fmt::format("{:.1f} kB", static_cast<double>(b) / 1e3);
  return fmt::format("{} B", b);
}

std::unique_ptr<record::McapReader> openTake(const std::string& path) {
  Result<std::unique_ptr<record::McapReader>> r = record::McapReader::open(path);
  if (!r) throw UserError(r.error());
  return std::move(r.value());
}

// ---- record ----

struct RecordOptions {
  std::string connect;
  std::string out;
  std::string stream = "default";
  int layers = -1;  // -1: every topic of the stream
  int level = -1;   // >= 0: light level K only (a `serve --weights cells` stream)
  double durationS = 0.0;
  bool noZstd = false;
  int highWaterMark = 1'000'000;
  double splitMb = 0.0;  // 0: one file
  std::string clientKey, serverKey;  // CURVE: this recorder's key file, the server's .pub
};

// take.mcap -> take-000.mcap, take-001.mcap, ... (--split-mb).
std::string splitName(const std::string& out, int part) {
  const std::filesystem::path p(out);
  std::filesystem::path stem = p;
  stem.replace_extension();
  return fmt::format("{}-{:03d}{}", stem.string(), part, p.has_extension() ? p.extension().string() : "");
}

void runRecord(RecordOptions& o) {
  if (!wire::validStreamId(o.stream)) throw UserError("--stream '" + o.stream + "': invalid id");
  net::SubscriberOptions so;
  so.receiveHighWaterMark = o.highWaterMark;  // the recorder's link does not drop
  so.curve = clientCurve(o.clientKey, o.serverKey);
  net::Context context;  // outlives the subscriber (declared before it)
  Result<std::unique_ptr<net::Subscriber>> sub = net::Subscriber::connect(context, o.connect, so);
  if (!sub) throw UserError(sub.error());
  net::Subscriber& s = *sub.value();
  std::vector<std::string> topics;
  if (o.layers < 0 && o.level < 0) {
    topics.push_back(wire::topicForStream(o.stream));  // every layer and every level
  } else {
    topics = {wire::topicForInfo(o.stream), wire::topicForHeartbeat(o.stream),
              wire::topicForStats(o.stream)};
    for (int k = 0; k <= o.layers; ++k) topics.push_back(wire::topicForLayer(o.stream, k));
    if (o.level >= 0) topics.push_back(wire::topicForLevel(o.stream, o.level));
  }
  for (const std::string& t : topics) {
    if (Status st = s.subscribe(t); !st) throw UserError(st.error());
  }
  if (o.splitMb < 0.0) throw UserError("--split-mb must be >= 0");
  record::McapWriterOptions wo;
  wo.zstd = !o.noZstd;
  // 0.9 s: with the 50 ms receive poll and the write, a kill -9 loses at most about 1 s.
  wo.chunkIntervalNs = 900'000'000;
  wo.library = std::string("lightstream-server ") + LS_VERSION;
  int part = 0;
  std::string path = o.splitMb > 0.0 ? splitName(o.out, part) : o.out;
  auto openPart = [&](const std::string& p) {
    Result<std::unique_ptr<record::McapWriter>> made = record::McapWriter::open(p, wo);
    if (!made) throw UserError(made.error());
    made.value()->setRecorderInfo("source", o.connect);
    made.value()->setRecorderInfo("part", std::to_string(part));
    return std::move(made.value());
  };
  std::unique_ptr<record::McapWriter> w = openPart(path);
  // systemd (deploy/systemd): READY once the file is open, WATCHDOG from the loop, STOPPING.
  sysd::Notifier sd;
  if (sd.enabled() || sd.unsupported()) spdlog::info("{}", sd.describe());
  sd.notifyReady("recording " + o.connect + " to " + path);
  spdlog::info("recording {} (stream '{}', {}) to {}", o.connect, o.stream,
               o.level >= 0    ? fmt::format("level {}", o.level)
               : o.layers < 0 ? std::string("every topic")
                              : fmt::format("layers 0..{}", o.layers),
               path);
  const auto splitBytes = static_cast<std::uint64_t>(o.splitMb * 1e6);
  std::string lastInfoTopic, lastInfo;  // each part starts with the stream's StreamInfo
  const std::uint64_t start = wire::monotonicNowNs();
  const auto durationNs = static_cast<std::uint64_t>(o.durationS * 1e9);
  std::uint64_t lastLost = 0, messages = 0, frames = 0, lost = 0, segments = 0;
  auto finish = [&]() {
    const record::McapWriterCounters c = w->counters();
    Status st = w->close();
    if (!st) throw UserError(st.error());
    messages += c.messages;
    frames += c.frames;
    lost += c.framesLost;
    segments += c.segments;
    spdlog::info("recorded {} messages ({} frames, {} lost, {} segments) in {} chunks, {} to {}",
                 c.messages, c.frames, c.framesLost, c.segments, w->counters().chunks,
                 fmtBytes(w->counters().fileBytes), path);
  };
  while (!gStop.load() && !w->failed()) {
    const std::uint64_t now = wire::monotonicNowNs();
    if (durationNs > 0 && now - start >= durationNs) break;
    std::optional<net::Message> m = s.receive(std::chrono::milliseconds(50));
    if (m) {
      if (wire::parseTopic(m->topic).kind == wire::TopicKind::kInfo) {
        lastInfoTopic = m->topic;
        lastInfo.assign(m->payload.begin(), m->payload.end());
      }
      w->write(m->topic, m->payload, wire::monotonicNowNs());
    }
    w->tick(wire::monotonicNowNs());
    sd.notifyWatchdog();
    if (w->counters().framesLost != lastLost) {
      spdlog::warn("{}: {} frames lost so far (sequence gaps)", path, w->counters().framesLost);
      lastLost = w->counters().framesLost;
    }
    if (splitBytes > 0 && w->counters().fileBytes >= splitBytes) {
      finish();
      path = splitName(o.out, ++part);
      w = openPart(path);
      sd.notifyStatus("recording " + o.connect + " to " + path);
      lastLost = 0;
      if (!lastInfoTopic.empty()) w->write(lastInfoTopic, wire::bytesOf(lastInfo), wire::monotonicNowNs());
    }
  }
  sd.notifyStopping();
  finish();
  if (part > 0) {
    spdlog::info("{} parts: {} messages, {} frames, {} lost, {} segments", part + 1, messages,
                 frames, lost, segments);
  }
}

// ---- play ----

struct PlayOptions {
  std::string path;
  std::string bind = "tcp://*:5555";
  std::string rate = "1";
  bool loop = false;
  double startS = 0.0;
  double endS = 0.0;  // 0: to the end
  double waitSubscriberS = 0.0;
  double maxGapS = 10.0;  // a longer pause in the take is shortened to this
};

void runPlay(PlayOptions& o) {
  double rate = 0.0;  // 0: as fast as possible
  if (o.rate != "max") {
    try {
      std::size_t used = 0;
      rate = std::stod(o.rate, &used);
      if (used != o.rate.size()) throw std::invalid_argument(o.rate);
    } catch (const std::exception&) {
      throw UserError("--rate '" + o.rate + "': a speed factor (1, 2, 0.5) or max");
    }
    if (!(rate > 0.0 && rate <= 1000.0)) throw UserError("--rate must be in (0, 1000] or max");
  }
  if (o.startS < 0.0 || o.endS < 0.0 || (o.endS > 0.0 && o.endS <= o.startS)) {
    throw UserError("--start and --end: seconds from the take's start, start < end");
  }
  std::unique_ptr<record::McapReader> reader = openTake(o.path);
  // The take's stream id and first StreamInfo (published first, so clients start at once).
  std::string stream = "default", infoTopic, infoPayload;
  std::uint64_t firstLog = 0;
  bool any = false;
  const record::McapReadResult probe = reader->read([&](const record::McapMessageView& m) {
    if (!any) firstLog = m.logTimeNs;
    any = true;
    firstLog = std::min(firstLog, m.logTimeNs);
    const wire::TopicParts parts = wire::parseTopic(m.channel->topic);
    if (parts.kind == wire::TopicKind::kInfo) {
      stream = parts.stream;
      infoTopic = m.channel->topic;
      infoPayload.assign(reinterpret_cast<const char*>(m.data.data()), m.data.size());
      return false;
    }
    return true;
  });
  for (const record::McapIssue& i : probe.issues) spdlog::warn("{}: {}", o.path, i.message);
  if (!any) throw UserError(o.path + ": no messages to play");
  if (infoTopic.empty()) spdlog::warn("{}: no StreamInfo in the take", o.path);

  net::PublisherOptions po;
  po.stream = stream;
  po.sendHighWaterMark = 1'000'000;  // a replay at full speed does not drop at a recorder
  net::Context context;  // outlives the publisher (declared before it)
  Result<std::unique_ptr<net::Publisher>> bound = net::Publisher::bind(context, o.bind, po);
  if (!bound) throw UserError(bound.error());
  net::Publisher& pub = *bound.value();
  spdlog::info("playing {} (stream '{}') on {} at rate {}{}", o.path, stream, pub.endpoint(),
               o.rate, o.loop ? ", looping" : "");
  using Clock = std::chrono::steady_clock;
  if (o.waitSubscriberS > 0.0) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(o.waitSubscriberS));
    while (!gStop.load() && pub.stats().subscriptions == 0 && Clock::now() < until) {
      pub.pump(std::chrono::milliseconds(20));
    }
    pub.pump(std::chrono::milliseconds(50));
  }
  const auto startNs = firstLog + static_cast<std::uint64_t>(o.startS * 1e9);
  const std::uint64_t endNs =
      o.endS > 0.0 ? firstLog + static_cast<std::uint64_t>(o.endS * 1e9) : ~0ull;
  std::uint64_t published = 0, passes = 0;
  // Jitter: how late each message went out against its schedule (rate 1 and 2).
  std::vector<double> lateUs;
  do {
    const Clock::time_point t0 = Clock::now();
    bool infoSent = false;
    // Pauses longer than --max-gap (or a damaged time far ahead) are cut short: skippedNs is
    // taken off the schedule, so play never waits on a time from the file for long.
    const auto maxGapNs = static_cast<std::uint64_t>(o.maxGapS * 1e9);
    std::uint64_t prevLog = startNs, skippedNs = 0;
    std::string pendingTopic = infoTopic, pendingInfo = infoPayload;
    record::McapReadResult res = reader->read([&](const record::McapMessageView& m) {
      if (gStop.load()) return false;
      const wire::TopicParts parts = wire::parseTopic(m.channel->topic);
      if (m.logTimeNs < startNs) {
        if (parts.kind == wire::TopicKind::kInfo) {
          pendingTopic = m.channel->topic;
          pendingInfo.assign(reinterpret_cast<const char*>(m.data.data()), m.data.size());
        }
        return true;
      }
      if (m.logTimeNs > endNs) return false;
      if (m.logTimeNs > prevLog && m.logTimeNs - prevLog > maxGapNs) {
        const std::uint64_t cut = m.logTimeNs - prevLog - maxGapNs;
        spdlog::warn("{}: a {:.1f} s pause in the take, played as {:g} s", o.path,
                     static_cast<double>(m.logTimeNs - prevLog) * 1e-9, o.maxGapS);
        skippedNs += cut;
      }
      prevLog = std::max(prevLog, m.logTimeNs);
      if (rate > 0.0) {
        const std::uint64_t at = m.logTimeNs - startNs >= skippedNs ? m.logTimeNs - startNs - skippedNs : 0;
        const auto due = t0 + std::chrono::nanoseconds(static_cast<std::int64_t>(
                                  static_cast<double>(at) / rate));
        for (Clock::time_point now = Clock::now(); now < due && !gStop.load(); now = Clock::now()) {
          const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(due - now);
          if (left.count() >= 2) {
            pub.pump(std::min(left - std::chrono::milliseconds(1), std::chrono::milliseconds(100)));
          } else {
            std::this_thread::sleep_until(due);
          }
        }
        if (lateUs.size() < 10'000'000) {
          lateUs.push_back(std::chrono::duration<double, std::micro>(Clock::now() - due).count());
        }
      }
      if (!infoSent && parts.kind != wire::TopicKind::kInfo && !pendingTopic.empty()) {
        pub.publish(pendingTopic, pendingInfo);
        ++published;
      }
      infoSent = true;
      pub.publish(m.channel->topic, m.data);
      ++published;
      return true;
    });
    for (const record::McapIssue& i : res.issues) spdlog::warn("{}: {}", o.path, i.message);
    ++passes;
  } while (o.loop && !gStop.load());
  // The publisher does not linger: give the last messages time to leave.
  for (int i = 0; i < 10 && !gStop.load(); ++i) pub.pump(std::chrono::milliseconds(50));
  std::string jitter;
  if (!lateUs.empty()) {
    std::sort(lateUs.begin(), lateUs.end());
    jitter = fmt::format(", lateness p50 {:.0f} us p99 {:.0f} us", lateUs[lateUs.size() / 2],
                         lateUs[std::min(lateUs.size() - 1, lateUs.size() * 99 / 100)]);
  }
  spdlog::info("played {} messages in {} pass{}{}; {} dropped", published, passes,
               passes == 1 ? "" : "es", jitter, pub.stats().dropped);
}

// ---- inspect ----

struct InspectOptions {
  std::string path;
  bool json = false;
  bool quick = false;
};

struct TopicTotals {
  std::uint64_t messages = 0, bytes = 0;
};

void runInspect(InspectOptions& o) {
  std::unique_ptr<record::McapReader> reader = openTake(o.path);
  nlohmann::ordered_json j;
  j["file"] = o.path;
  j["file_bytes"] = reader->fileSize();
  j["library"] = reader->library();
  j["summary"] = reader->hasSummary();
  std::map<std::string, TopicTotals> topics;
  std::uint64_t first = 0, last = 0, messages = 0;
  std::set<int> layers, levels;
  std::vector<nlohmann::ordered_json> infos;
  record::StreamTracker tracker;
  record::McapReadResult res;
  const bool scan = !(o.quick && reader->hasSummary());
  if (scan) {
    res = reader->read([&](const record::McapMessageView& m) {
      if (messages == 0) first = last = m.logTimeNs;
      first = std::min(first, m.logTimeNs);
      last = std::max(last, m.logTimeNs);
      ++messages;
      TopicTotals& t = topics[m.channel->topic];
      ++t.messages;
      t.bytes += m.data.size();
      const wire::TopicParts parts = wire::parseTopic(m.channel->topic);
      if (parts.layer) layers.insert(*parts.layer);
      if (parts.level) levels.insert(*parts.level);
      if (tracker.feed(m.channel->topic, m.data) && parts.kind == wire::TopicKind::kInfo &&
          infos.size() < 1000) {
        if (Result<wire::StreamInfoData> info = wire::decodeStreamInfo(m.data)) {
          infos.push_back({{"stream", info->streamId},
                           {"source", info->source},
                           {"light_count", info->lightCount},
                           {"layers", info->layerBoundaries.size()},
                           {"levels", info->levels.size()},
                           {"level_weighting", info->levelWeighting},
                           {"method", info->method},
                           {"fps", info->fps}});
        }
      }
      return true;
    });
  } else {
    const record::McapStatistics& st = *reader->statistics();
    first = st.messageStartTime;
    last = st.messageEndTime;
    messages = st.messageCount;
    for (const auto& [id, n] : st.channelMessageCounts) {
      auto it = reader->channels().find(id);
      if (it == reader->channels().end()) continue;
      topics[it->second.topic].messages = n;
      const wire::TopicParts parts = wire::parseTopic(it->second.topic);
      if (parts.layer) layers.insert(*parts.layer);
      if (parts.level) levels.insert(*parts.level);
    }
  }
  // The recorder's own counts (absent when it was killed before closing).
  std::optional<std::map<std::string, std::string>> recorder;
  nlohmann::ordered_json segments = nlohmann::ordered_json::array();
  for (const record::McapMetadata& md : reader->metadata()) {
    if (md.name == "lightstream.recorder") recorder = md.values;
    if (md.name == "lightstream.segment") segments.push_back(md.values);
  }
  if (!scan && recorder) {
    for (auto& [topic, t] : topics) {
      auto it = recorder->find("bytes:" + topic);
      if (it != recorder->end()) t.bytes = std::strtoull(it->second.c_str(), nullptr, 10);
    }
  }
  // Frames: layer 0 messages; a take of levels only (or of one level) counts its lowest level
  std::uint64_t frames = 0;
  const std::optional<int> frameLevel =
      layers.count(0) || levels.empty() ? std::nullopt : std::optional<int>(*levels.begin());
  for (const auto& [topic, t] : topics) {
    const wire::TopicParts parts = wire::parseTopic(topic);
    if ((!frameLevel && parts.layer == 0) || (frameLevel && parts.level == frameLevel))
      frames += t.messages;
  }
  const double duration = messages > 0 ? static_cast<double>(last - first) * 1e-9 : 0.0;
  j["duration_s"] = duration;
  j["messages"] = messages;
  j["frames"] = frames;
  j["rate_hz"] = duration > 0.0 && frames > 1 ? static_cast<double>(frames - 1) / duration : 0.0;
  j["layers"] = layers.size();
  j["levels"] = levels.size();
  if (scan) {
    j["sequence_gaps"] = tracker.gaps();
    j["frames_missing"] = tracker.framesLost();
    j["streams"] = infos;
  }
  j["segments"] = segments;
  nlohmann::ordered_json per = nlohmann::ordered_json::object();
  for (const auto& [topic, t] : topics) per[topic] = {{"messages", t.messages}, {"bytes", t.bytes}};
  j["topics"] = per;
  if (recorder) {
    auto get = [&](const char* k) -> std::string {
      auto it = recorder->find(k);
      return it == recorder->end() ? "" : it->second;
    };
    j["recorder"] = {{"frames_lost", std::strtoull(get("frames_lost").c_str(), nullptr, 10)},
                     {"messages_dropped", std::strtoull(get("messages_dropped").c_str(), nullptr, 10)},
                     {"compression", get("compression")},
                     {"source", get("source")}};
  } else {
    j["recorder"] = nullptr;
  }
  nlohmann::ordered_json crc;
  if (scan) {
    crc["checked"] = true;
    crc["chunks"] = res.chunks + res.badChunks;
    crc["bad_chunks"] = res.badChunks;
    nlohmann::ordered_json issues = nlohmann::ordered_json::array();
    for (const record::McapIssue& i : reader->openIssues()) issues.push_back(i.message);
    for (const record::McapIssue& i : res.issues) issues.push_back(i.message);
    crc["issues"] = issues;
  } else {
    crc["checked"] = false;
    crc["chunks"] = reader->chunkIndexes().size();
  }
  j["check"] = crc;
  j["complete"] = scan ? res.complete : true;

  if (o.json) {
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s: %s, %s\n", o.path.c_str(), fmtBytes(reader->fileSize()).c_str(),
                reader->hasSummary() ? "closed (summary)" : "no summary (unclosed or truncated)");
    std::printf("duration %.3f s, %llu messages, %llu frames at %.2f Hz, %zu layers, %zu levels\n",
                duration,
                static_cast<unsigned long long>(messages), static_cast<unsigned long long>(frames),
                j["rate_hz"].get<double>(), layers.size(), levels.size());
    if (scan) {
      std::printf("sequence gaps: %llu (%llu frames missing)\n",
                  static_cast<unsigned long long>(tracker.gaps()),
                  static_cast<unsigned long long>(tracker.framesLost()));
    }
    if (recorder) {
      std::printf("recorder: %s frames lost, %s messages dropped, compression %s\n",
                  (*recorder)["frames_lost"].c_str(), (*recorder)["messages_dropped"].c_str(),
                  (*recorder)["compression"].c_str());
    } else {
      std::printf("recorder: no closing record (killed or truncated; try recover)\n");
    }
    for (const auto& s : segments) {
      std::printf("segment %s: %s (%s lights, %s layers, %s levels, %s)\n",
                  s.value("segment", "?").c_str(), s.value("reason", "").c_str(),
                  s.value("light_count", "?").c_str(), s.value("layers", "?").c_str(),
                  s.value("levels", "0").c_str(), s.value("source", "").c_str());
    }
    for (const auto& [topic, t] : topics) {
      std::printf("  %-32s %8llu messages %12s\n", topic.c_str(),
                  static_cast<unsigned long long>(t.messages), fmtBytes(t.bytes).c_str());
    }
    if (scan) {
      std::printf("CRC check: %llu chunks, %llu bad\n",
                  static_cast<unsigned long long>(res.chunks + res.badChunks),
                  static_cast<unsigned long long>(res.badChunks));
      for (const record::McapIssue& i : reader->openIssues()) std::printf("  %s\n", i.message.c_str());
      for (const record::McapIssue& i : res.issues) std::printf("  %s\n", i.message.c_str());
    } else {
      std::printf("CRC check: skipped (--quick), %zu chunks\n", reader->chunkIndexes().size());
    }
  }
  std::fflush(stdout);
  if (scan && res.badChunks > 0) {
    throw UserError(fmt::format("{}: {} damaged chunk{} (their messages are unreadable)", o.path,
                                res.badChunks, res.badChunks == 1 ? "" : "s"));
  }
}

// ---- export ----

struct ExportOptions {
  std::string path;
  std::string json;
  std::string stream;  // empty: the take's first stream
  int layers = -1;
  int level = -1;      // >= 0: light level K of a take with levels
};

void runExport(ExportOptions& o) {
  std::unique_ptr<record::McapReader> reader = openTake(o.path);
  std::string stream = o.stream;
  if (stream.empty()) {
    (void)reader->read([&](const record::McapMessageView& m) {
      const wire::TopicParts parts = wire::parseTopic(m.channel->topic);
      if (parts.kind == wire::TopicKind::kOther) return true;
      stream = parts.stream;
      return false;
    });
    if (stream.empty()) throw UserError(o.path + ": no lightstream messages");
  }
  wire::FrameReceiverOptions ro;
  ro.stream = stream;
  if (o.layers >= 0 && o.level >= 0) throw UserError("give --layers or --level, not both");
  ro.budget.layers = o.level >= 0 ? o.level + 1 : (o.layers >= 0 ? o.layers + 1 : 0);
  // Cells by default (the largest level; the layers, said once, for a take without levels);
  // --layers takes the layers.
  ro.budget.weights = o.layers >= 0 ? wire::StreamWeights::Equal : wire::StreamWeights::Cells;
  wire::FrameReceiver receiver(ro);
  std::vector<LightFrame> frames;
  const record::McapReadResult res = reader->read([&](const record::McapMessageView& m) {
    receiver.feed(m.channel->topic, m.data, m.logTimeNs);
    while (std::optional<wire::ReceivedFrame> f = receiver.take()) {
      frames.push_back({f->meta.sequence, std::move(f->lights), std::move(f->extents)});
    }
    return true;
  });
  for (const record::McapIssue& i : res.issues) spdlog::warn("{}: {}", o.path, i.message);
  while (std::optional<std::string> e = receiver.takeEvent()) spdlog::info("{}: {}", o.path, *e);
  JsonMeta meta;
  meta.set("stream", stream)
      .set("source", o.path)
      .set("segments", static_cast<std::int64_t>(receiver.stats().segments))
      .set("missed", static_cast<std::int64_t>(receiver.stats().missedFrames));
  if (Status st = writeSequenceJson(o.json, frames, &meta); !st) throw UserError(st.error());
  spdlog::info("exported {} frames of stream '{}' ({} segments) to {}", frames.size(), stream,
               receiver.stats().segments, o.json);
  if (receiver.stats().rejectedTotal() > 0) {
    spdlog::warn("{}: {}", o.path, receiver.stats().describeRejections());
  }
}

// ---- recover ----

struct RecoverOptions {
  std::string in, out;
  bool noZstd = false;
};

void runRecover(RecoverOptions& o) {
  record::McapWriterOptions wo;
  wo.zstd = !o.noZstd;
  wo.library = std::string("lightstream-server ") + LS_VERSION;
  Result<record::RecoverReport> r = record::recover(o.in, o.out, wo);
  if (!r) throw UserError(r.error());
  for (const record::McapIssue& i : r->issues) spdlog::warn("{}: {}", o.in, i.message);
  spdlog::info("recovered {} messages from {} chunks ({} damaged, {} lost at the end) to {}",
               r->messages, r->chunks, r->badChunks, fmtBytes(r->lostBytes), o.out);
}

}  // namespace

void addRecordCommands(CLI::App& app) {
  {
    auto o = std::make_shared<RecordOptions>();
    CLI::App* cmd = app.add_subcommand("record", "Record a light stream (live or relayed) to MCAP");
    cmd->add_option("--connect", o->connect, "ZeroMQ endpoint of a server or relay")->required();
    cmd->add_option("-o,--out", o->out, "MCAP file to write")->required();
    cmd->add_option("--stream", o->stream, "Stream id")->capture_default_str();
    CLI::Option* layers =
        cmd->add_option("--layers", o->layers, "Record layers 0..K only (default: every topic)");
    cmd->add_option("--level", o->level,
                    "Record light level K only (a `serve --weights cells` stream; default: every "
                    "topic)")
        ->excludes(layers);
    cmd->add_option("--duration", o->durationS, "Stop after this many seconds (0: until SIGINT)")
        ->capture_default_str();
    cmd->add_flag("--no-zstd", o->noZstd, "Store chunks uncompressed");
    cmd->add_option("--hwm", o->highWaterMark, "Receive queue, messages (0: unlimited)")
        ->capture_default_str();
    cmd->add_option("--split-mb", o->splitMb,
                    "Start a new file (OUT-000.mcap, OUT-001.mcap, ...) every M megabytes; each "
                    "part begins with the stream's StreamInfo");
    cmd->add_option("--client-key", o->clientKey,
                    "CURVE: this recorder's key file (keygen .key); its .pub must be allowed");
    cmd->add_option("--server-key", o->serverKey, "CURVE: the server's or relay's public key (.pub)");
    cmd->callback([o] { runRecord(*o); });
  }
  {
    auto o = std::make_shared<PlayOptions>();
    CLI::App* cmd = app.add_subcommand(
        "play", "Publish a recorded take again with its original timing, as a live server does");
    cmd->add_option("take", o->path, "MCAP file")->required();
    cmd->add_option("--bind", o->bind, "ZeroMQ endpoint to publish on")->capture_default_str();
    cmd->add_option("--rate", o->rate, "Speed: 1, 2, 0.5, ... or max")->capture_default_str();
    cmd->add_flag("--loop", o->loop, "Start again at the end (clients see a new segment)");
    cmd->add_option("--start", o->startS, "Start this many seconds into the take");
    cmd->add_option("--end", o->endS, "Stop this many seconds into the take");
    cmd->add_option("--wait-subscriber", o->waitSubscriberS,
                    "Wait up to this many seconds for a first subscriber before playing");
    cmd->add_option("--max-gap", o->maxGapS, "Play a longer pause of the take as this many seconds")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 3600.0));
    cmd->callback([o] { runPlay(*o); });
  }
  {
    auto o = std::make_shared<InspectOptions>();
    CLI::App* cmd = app.add_subcommand(
        "inspect", "Describe a take: duration, frames, rate, gaps, layers, bytes, CRC check");
    cmd->add_option("take", o->path, "MCAP file")->required();
    cmd->add_flag("--json", o->json, "Print the report as JSON");
    cmd->add_flag("--quick", o->quick, "Use the summary only (no CRC check, no gap count)");
    cmd->callback([o] { runInspect(*o); });
  }
  {
    auto o = std::make_shared<ExportOptions>();
    CLI::App* cmd = app.add_subcommand(
        "export", "Write a take's frames as the sample command's sequence JSON");
    cmd->add_option("take", o->path, "MCAP file")->required();
    cmd->add_option("--json", o->json, "Output JSON file ({\"frames\": [...]})")->required();
    cmd->add_option("--stream", o->stream, "Stream id (default: the take's first)");
    cmd->add_option("--layers", o->layers, "Take layers 0..K (default: all)");
    cmd->add_option("--level", o->level, "Take light level K (a take with levels)");
    cmd->callback([o] { runExport(*o); });
  }
  {
    auto o = std::make_shared<RecoverOptions>();
    CLI::App* cmd = app.add_subcommand(
        "recover", "Rebuild a truncated or unclosed take from its whole chunks");
    cmd->add_option("broken", o->in, "MCAP file to read")->required();
    cmd->add_option("-o,--out", o->out, "MCAP file to write")->required();
    cmd->add_flag("--no-zstd", o->noZstd, "Store chunks uncompressed");
    cmd->callback([o] { runRecover(*o); });
  }
}

}  // namespace ls::cli
