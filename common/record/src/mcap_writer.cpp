// The lightstream layer's take writer and stream tracker: see mcap.h. The MCAP records
// themselves are the generic layer's (mcap_file_writer.cpp).
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include "lightstream/v1/lightstream.pb.h"
#include "ls/record/mcap.h"
#include "ls/wire/frame.h"
#include "ls/wire/topic.h"

namespace ls::record {

// ---- Schema ----
const std::string& lightstreamDescriptorSet() {
  static const std::string set = [] {
    google::protobuf::FileDescriptorSet fds;
    std::vector<const google::protobuf::FileDescriptor*> done;
    // Dependencies first (the specification asks for a self-contained set).
    std::function<void(const google::protobuf::FileDescriptor*)> add =
        [&](const google::protobuf::FileDescriptor* f) {
          for (const auto* d : done) {
            if (d == f) return;
          }
          for (int i = 0; i < f->dependency_count(); ++i) add(f->dependency(i));
          done.push_back(f);
          f->CopyTo(fds.add_file());
        };
    add(lightstream::v1::LightFrame::descriptor()->file());
    return fds.SerializeAsString();
  }();
  return set;
}

std::string schemaNameForTopic(std::string_view topic) {
  switch (wire::parseTopic(topic).kind) {
    case wire::TopicKind::kLayer:
    case wire::TopicKind::kLevel: return "lightstream.v1.LightFrame";
    case wire::TopicKind::kInfo: return "lightstream.v1.StreamInfo";
    case wire::TopicKind::kHeartbeat: return "lightstream.v1.Heartbeat";
    case wire::TopicKind::kStats: return "lightstream.v1.Stats";
    case wire::TopicKind::kBackdrop: return "lightstream.v1.EnvironmentImage";
    case wire::TopicKind::kOther: break;
  }
  return "";
}

namespace {

// A varint field of a protobuf message, read without parsing the rest (bounded scan: every
// step consumes at least one byte). 0 if absent (proto3's default), nullopt if the bytes are
// not well-formed protobuf.
std::optional<std::uint64_t> varintField(std::span<const std::uint8_t> b, std::uint32_t field) {
  std::size_t i = 0;
  auto varint = [&](std::uint64_t& v) {
    v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (i >= b.size()) return false;
      const std::uint8_t byte = b[i++];
      v |= static_cast<std::uint64_t>(byte & 0x7Fu) << shift;
      if (!(byte & 0x80u)) return true;
    }
    return false;
  };
  std::uint64_t found = 0;
  while (i < b.size()) {
    std::uint64_t key = 0, v = 0;
    if (!varint(key)) return std::nullopt;
    const auto wireType = static_cast<std::uint32_t>(key & 7u);
    const std::uint64_t number = key >> 3;
    switch (wireType) {
      case 0:
        if (!varint(v)) return std::nullopt;
        if (number == field) found = v;
        break;
      case 1:
        if (b.size() - i < 8) return std::nullopt;
        i += 8;
        break;
      case 2:
        if (!varint(v) || v > b.size() - i) return std::nullopt;
        i += static_cast<std::size_t>(v);
        break;
      case 5:
        if (b.size() - i < 4) return std::nullopt;
        i += 4;
        break;
      default: return std::nullopt;
    }
  }
  return found;
}

}  // namespace

std::optional<std::uint64_t> payloadTimeNs(std::string_view topic,
                                           std::span<const std::uint8_t> payload) {
  // LightFrame.capture_time_ns, Heartbeat.publish_time_ns, Stats.publish_time_ns and
  // EnvironmentImage.capture_time_ns are all field 5 of their message.
  switch (wire::parseTopic(topic).kind) {
    case wire::TopicKind::kLayer:
    case wire::TopicKind::kLevel:
    case wire::TopicKind::kHeartbeat:
    case wire::TopicKind::kStats:
    case wire::TopicKind::kBackdrop: {
      std::optional<std::uint64_t> t = varintField(payload, 5);
      if (t && *t != 0) return t;
      return std::nullopt;
    }
    default: return std::nullopt;
  }
}

// ---- Stream tracker ----

std::optional<std::string> StreamTracker::feed(std::string_view topic,
                                               std::span<const std::uint8_t> payload) {
  const wire::TopicParts parts = wire::parseTopic(topic);
  if (parts.kind == wire::TopicKind::kInfo) {
    // The levels' error estimates change from one repeat of StreamInfo to the next (1.2): they
    // describe recent frames, not the stream, and are left out of the comparison
    std::string canonical;
    if (Result<wire::StreamInfoData> info = wire::decodeStreamInfo(payload);
        info && !info->levels.empty()) {
      info->levelError.clear();
      canonical = wire::encodeStreamInfo(info.value());
    } else {
      canonical.assign(reinterpret_cast<const char*>(payload.data()), payload.size());
    }
    const std::string_view bytes = canonical;
    auto it = lastInfo_.find(parts.stream);
    std::string reason;
    if (it == lastInfo_.end()) {
      reason = "first StreamInfo";
    } else if (it->second != bytes) {
      reason = "StreamInfo changed";
    } else {
      return std::nullopt;
    }
    lastInfo_[parts.stream] = std::string(bytes);
    streams_.erase(parts.stream);
    ++segments_;
    return reason;
  }
  // Frames: the sequence numbers of layer 0 and of the levels (every layer and level of a
  // frame carries the frame's sequence).
  const bool layer0 = parts.kind == wire::TopicKind::kLayer && parts.layer == 0;
  const bool level = parts.kind == wire::TopicKind::kLevel;
  if (!layer0 && !level) return std::nullopt;
  const std::optional<std::uint64_t> seq = varintField(payload, 4);
  if (!seq) return std::nullopt;
  Stream& s = streams_[parts.stream];
  auto t = s.topics.find(topic);
  if (t != s.topics.end()) {
    if (*seq == t->second) return std::nullopt;  // a repeat (the newest value re-sent)
    if (*seq < t->second) {
      // Back on a topic that had a later frame: the stream restarted.
      std::string reason = "sequence went back from " + std::to_string(s.newest.value_or(t->second)) +
                           " to " + std::to_string(*seq);
      s = Stream{};
      s.newest = *seq;
      s.topics.emplace(std::string(topic), *seq);
      ++frames_;
      ++segments_;
      return reason;
    }
    t->second = *seq;
  } else {
    if (s.newest && *seq < *s.newest) {
      ++stale_;  // a late joiner's re-send of an older frame's topic, first met now
      return std::nullopt;
    }
    s.topics.emplace(std::string(topic), *seq);
  }
  if (!s.newest) {
    ++frames_;
    s.newest = *seq;
  } else if (*seq > *s.newest) {
    if (*seq > *s.newest + 1) {
      lost_ += *seq - *s.newest - 1;
      ++gaps_;
    }
    ++frames_;
    s.newest = *seq;
  }
  return std::nullopt;
}

// ---- Take writer ----

namespace {
const char* kStopped =
    "; recording stopped (the file up to the last whole chunk stays readable: lightstream-server "
    "recover)";
}  // namespace

namespace {
// The generic layer's options of a take writer's (chunking, compression, library name).
mcap::WriterOptions formatOptions(const McapWriterOptions& options) {
  mcap::WriterOptions fo;
  fo.zstd = options.zstd;
  fo.zstdLevel = options.zstdLevel;
  fo.chunkBytes = options.chunkBytes;
  fo.chunkIntervalNs = options.chunkIntervalNs;
  fo.library = options.library;
  return fo;
}
}  // namespace

Result<std::unique_ptr<McapWriter>> McapWriter::open(const std::filesystem::path& path,
                                                     McapWriterOptions options) {
  auto error = std::make_shared<std::string>();
  mcap::WriterOptions fo = formatOptions(options);
  fo.onError = [error, cb = options.onError](const std::string& e) {
    *error = e + kStopped;
    if (cb) cb(*error);
  };
  Result<std::unique_ptr<mcap::Writer>> file = mcap::Writer::open(path, std::move(fo));
  if (!file) return file.status();
  return std::unique_ptr<McapWriter>(
      new McapWriter(std::move(file.value()), std::move(options), std::move(error)));
}

McapWriter::McapWriter(std::unique_ptr<mcap::Writer> file, McapWriterOptions options,
                       std::shared_ptr<std::string> error)
    : file_(std::move(file)), options_(std::move(options)), sharedError_(std::move(error)) {}

McapWriter::~McapWriter() { (void)close(); }

bool McapWriter::failed() const { return file_->failed(); }
const std::filesystem::path& McapWriter::path() const { return file_->path(); }

McapWriterCounters McapWriter::counters() const {
  const mcap::WriterCounters& f = file_->counters();
  McapWriterCounters c;
  c.messages = f.messages;
  c.bytes = f.bytes;
  c.chunks = f.chunks;
  c.fileBytes = f.fileBytes;
  c.dropped = f.dropped + refused_;
  c.frames = tracker_.frames();
  c.framesLost = tracker_.framesLost();
  c.segments = tracker_.segments();
  return c;
}

std::optional<std::uint16_t> McapWriter::channelFor(std::string_view topic) {
  if (std::optional<std::uint16_t> id = file_->channelId(topic)) return id;
  if (file_->channelCount() >= kMaxChannels) return std::nullopt;
  const std::string schemaName = schemaNameForTopic(topic);
  const std::uint16_t schemaId =
      schemaName.empty() ? 0 : file_->addSchema(schemaName, "protobuf", lightstreamDescriptorSet());
  return file_->addChannel(topic, schemaId, schemaId != 0 ? "protobuf" : "application/octet-stream");
}

void McapWriter::trackStream(std::string_view topic, std::span<const std::uint8_t> payload,
                             std::uint64_t logTimeNs) {
  const std::optional<std::string> reason = tracker_.feed(topic, payload);
  if (!reason || !options_.trackSegments) return;
  const wire::TopicParts parts = wire::parseTopic(topic);
  std::map<std::string, std::string> m{{"segment", std::to_string(tracker_.segments() - 1)},
                                       {"stream", parts.stream},
                                       {"reason", *reason},
                                       {"log_time_ns", std::to_string(logTimeNs)}};
  if (parts.kind == wire::TopicKind::kInfo) {
    if (Result<wire::StreamInfoData> info = wire::decodeStreamInfo(payload)) {
      m["light_count"] = std::to_string(info->lightCount);
      m["layers"] = std::to_string(info->layerBoundaries.size());
      m["levels"] = std::to_string(info->levels.size());
      m["method"] = info->method;
      m["source"] = info->source;
      m["fps"] = std::to_string(info->fps);
    }
  }
  writeMetadata("lightstream.segment", m);
}

bool McapWriter::write(std::string_view topic, std::span<const std::uint8_t> payload,
                       std::uint64_t logTimeNs) {
  return writeMessage(topic, payload, logTimeNs,
                      payloadTimeNs(topic, payload).value_or(logTimeNs));
}

bool McapWriter::writeMessage(std::string_view topic, std::span<const std::uint8_t> payload,
                              std::uint64_t logTimeNs, std::uint64_t publishTimeNs,
                              std::optional<std::uint32_t> sequence) {
  if (file_->failed() || file_->closed() ||
      (file_->channelCount() >= kMaxChannels && !file_->channelId(topic))) {
    ++refused_;
    return false;
  }
  trackStream(topic, payload, logTimeNs);
  const std::optional<std::uint16_t> ch = channelFor(topic);
  if (!ch) {
    ++refused_;
    return false;
  }
  const std::uint64_t before = file_->counters().messages;
  const bool ok = file_->write(*ch, payload, logTimeNs, publishTimeNs, sequence);
  if (file_->counters().messages > before) topicBytes_[std::string(topic)] += payload.size();
  return ok;
}

bool McapWriter::writeMetadata(std::string_view name,
                               const std::map<std::string, std::string>& values) {
  return file_->writeMetadata(name, values);
}

void McapWriter::tick(std::uint64_t nowNs) { file_->tick(nowNs); }
bool McapWriter::flush() { return file_->flush(); }

std::map<std::string, std::string> recorderMetadata(
    const McapWriterCounters& c, bool zstd,
    const std::map<std::string, std::uint64_t, std::less<>>& topicBytes) {
  std::map<std::string, std::string> rec{{"messages", std::to_string(c.messages)},
                                         {"frames", std::to_string(c.frames)},
                                         {"frames_lost", std::to_string(c.framesLost)},
                                         {"messages_dropped", std::to_string(c.dropped)},
                                         {"segments", std::to_string(c.segments)},
                                         {"chunks", std::to_string(c.chunks)},
                                         {"compression", zstd ? "zstd" : "none"}};
  for (const auto& [topic, bytes] : topicBytes) rec["bytes:" + topic] = std::to_string(bytes);
  return rec;
}

Status McapWriter::close() {
  if (!file_->closed() && !file_->failed()) {
    file_->flush();
    std::map<std::string, std::string> rec = recorderMetadata(counters(), options_.zstd, topicBytes_);
    for (const auto& [k, v] : extra_) rec[k] = v;
    file_->writeMetadata("lightstream.recorder", rec);
  }
  if (Status st = file_->close(); !st) return makeError(st.code(), error());
  return Status();
}

// ---- Recovery of a take ----

Result<RecoverReport> recover(const std::filesystem::path& in, const std::filesystem::path& out,
                              McapWriterOptions options) {
  mcap::WriterOptions fo = formatOptions(options);
  fo.onError = options.onError;
  // The segments of the input are copied; its recorder record is replaced by one that counts
  // what was recovered.
  StreamTracker tracker;
  std::map<std::string, std::uint64_t, std::less<>> topicBytes;
  mcap::RecoverHooks hooks;
  hooks.keepMetadata = [](const McapMetadata& m) { return m.name != "lightstream.recorder"; };
  hooks.onMessage = [&](const McapMessageView& m) {
    (void)tracker.feed(m.channel->topic, m.data);
    topicBytes[m.channel->topic] += m.data.size();
  };
  hooks.beforeClose = [&](mcap::Writer& w, const RecoverReport& r) {
    if (!w.flush()) return;
    McapWriterCounters c;
    c.messages = w.counters().messages;
    c.bytes = w.counters().bytes;
    c.chunks = w.counters().chunks;
    c.dropped = w.counters().dropped;
    c.frames = tracker.frames();
    c.framesLost = tracker.framesLost();
    c.segments = tracker.segments();
    std::map<std::string, std::string> rec = recorderMetadata(c, options.zstd, topicBytes);
    rec["recovered_from"] = in.filename().string();
    rec["recovered_lost_bytes"] = std::to_string(r.lostBytes);
    w.writeMetadata("lightstream.recorder", rec);
  };
  return mcap::recover(in, out, std::move(fo), hooks);
}

}  // namespace ls::record
