// McapWriter: see mcap.h. Records are built in memory and each chunk (with its message
// indexes) goes to the file in one write loop, so the file on disk always ends at a record
// boundary unless the disk failed mid-write (then the reader sees a truncated last record).
#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <zstd.h>

#include "lightstream/v1/lightstream.pb.h"
#include "ls/record/mcap.h"
#include "ls/wire/frame.h"
#include "ls/wire/topic.h"
#include "mcap_common.h"

namespace ls::record {

using namespace detail;

// ---- CRC-32 (reflected polynomial 0xEDB88320), table built once ----
std::uint32_t crc32Update(std::uint32_t crc, const void* data, std::size_t size) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint32_t c = ~crc;
  for (std::size_t i = 0; i < size; ++i) c = table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return ~c;
}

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

// ---- Writer ----

Result<std::unique_ptr<McapWriter>> McapWriter::open(const std::filesystem::path& path,
                                                     McapWriterOptions options) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Error{path.string() + ": cannot create (" + std::strerror(errno) + ")"};
  if (options.chunkBytes == 0) options.chunkBytes = 1;
  std::unique_ptr<McapWriter> w(new McapWriter(fd, path, std::move(options)));
  std::string head(reinterpret_cast<const char*>(kMcapMagic), 8);
  std::string header;
  putStr(header, "");  // profile: none of the well-known ones (ros1, ros2)
  putStr(header, w->options_.library);
  head += recordOf(static_cast<std::uint8_t>(Op::kHeader), header);
  if (!w->put(head)) return Error{w->error()};
  return w;
}

McapWriter::McapWriter(int fd, std::filesystem::path path, McapWriterOptions options)
    : fd_(fd), path_(std::move(path)), options_(std::move(options)) {}

McapWriter::~McapWriter() { (void)close(); }

void McapWriter::fail(std::string why) {
  if (failed_) return;
  failed_ = true;
  error_ = path_.string() + ": " + why + "; recording stopped (the file up to the last whole "
           "chunk stays readable: lightstream-server recover)";
  if (options_.onError) options_.onError(error_);
}

bool McapWriter::put(const std::string& bytes) {
  if (failed_ || fd_ < 0) return false;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = n < 0 ? errno : ENOSPC;
      fail(std::string("write failed (") + std::strerror(e) + ")");
      offset_ += done;
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  dataCrc_ = crc32Update(dataCrc_, bytes.data(), bytes.size());
  offset_ += bytes.size();
  counters_.fileBytes = offset_;
  return true;
}

std::uint16_t McapWriter::channelFor(std::string_view topic) {
  if (auto it = channelIds_.find(topic); it != channelIds_.end()) return it->second;
  const std::string schemaName = schemaNameForTopic(topic);
  std::uint16_t schemaId = 0;
  std::string out;
  if (!schemaName.empty()) {
    if (auto it = schemaIds_.find(schemaName); it != schemaIds_.end()) {
      schemaId = it->second;
    } else {
      schemaId = static_cast<std::uint16_t>(schemaIds_.size() + 1);  // 0 means "no schema"
      std::string s;
      putLe<std::uint16_t>(s, schemaId);
      putStr(s, schemaName);
      putStr(s, "protobuf");
      putStr(s, lightstreamDescriptorSet());
      std::string rec = recordOf(static_cast<std::uint8_t>(Op::kSchema), s);
      out += rec;
      schemaRecords_.push_back(std::move(rec));
      schemaIds_.emplace(schemaName, schemaId);
    }
  }
  const auto id = static_cast<std::uint16_t>(channelIds_.size());
  std::string c;
  putLe<std::uint16_t>(c, id);
  putLe<std::uint16_t>(c, schemaId);
  putStr(c, topic);
  putStr(c, schemaId != 0 ? "protobuf" : "application/octet-stream");
  putMap(c, {});
  std::string rec = recordOf(static_cast<std::uint8_t>(Op::kChannel), c);
  out += rec;
  channelRecords_.push_back(std::move(rec));
  channelIds_.emplace(std::string(topic), id);
  channelCounts_.push_back(0);
  channelSeq_.push_back(0);
  // Into the chunk that holds the channel's first message, ahead of it: covered by the chunk's
  // CRC, so damage can hide a channel (its messages are then skipped) but never rename one.
  chunk_ += out;
  return id;
}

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
    lastSequence_.erase(parts.stream);
    ++segments_;
    return reason;
  }
  // Frames are counted on layer 0, or on the first level message of a frame that no layer 0
  // announced (a stream of levels only, or a take of one level; a stream of both writes layer 0
  // before the levels, and every level of a frame carries the frame's sequence)
  const bool layer0 = parts.kind == wire::TopicKind::kLayer && parts.layer == 0;
  const bool level = parts.kind == wire::TopicKind::kLevel;
  if (!layer0 && !level) return std::nullopt;
  const std::optional<std::uint64_t> seq = varintField(payload, 4);
  if (!seq) return std::nullopt;
  auto it = lastSequence_.find(parts.stream);
  if (level && it != lastSequence_.end() && *seq == it->second) return std::nullopt;
  ++frames_;
  if (it == lastSequence_.end()) {
    lastSequence_.emplace(parts.stream, *seq);
  } else if (*seq > it->second) {
    if (*seq > it->second + 1) {
      lost_ += *seq - it->second - 1;
      ++gaps_;
    }
    it->second = *seq;
  } else if (*seq < it->second) {
    std::string reason = "sequence went back from " + std::to_string(it->second) + " to " +
                         std::to_string(*seq);
    it->second = *seq;
    ++segments_;
    return reason;
  }
  return std::nullopt;
}

void McapWriter::trackStream(std::string_view topic, std::span<const std::uint8_t> payload,
                             std::uint64_t logTimeNs) {
  const std::optional<std::string> reason = tracker_.feed(topic, payload);
  counters_.frames = tracker_.frames();
  counters_.framesLost = tracker_.framesLost();
  counters_.segments = tracker_.segments();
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
  if (failed_ || closed_ || (channelIds_.size() >= kMaxChannels && !channelIds_.contains(topic))) {
    ++counters_.dropped;
    return false;
  }
  trackStream(topic, payload, logTimeNs);
  if (chunkOpen_ && logTimeNs >= chunkStart_ &&
      logTimeNs - chunkStart_ >= options_.chunkIntervalNs) {
    closeChunk();
  }
  if (failed_) {
    ++counters_.dropped;
    return false;
  }
  if (!chunkOpen_) {
    chunkOpen_ = true;
    chunkStart_ = chunkEnd_ = logTimeNs;
  }
  const std::uint16_t ch = channelFor(topic);
  chunkStart_ = std::min(chunkStart_, logTimeNs);
  chunkEnd_ = std::max(chunkEnd_, logTimeNs);
  chunkIndex_[ch].emplace_back(logTimeNs, chunk_.size());
  std::string m;
  putLe<std::uint16_t>(m, ch);
  putLe<std::uint32_t>(m, sequence.value_or(channelSeq_[ch]));
  putLe<std::uint64_t>(m, logTimeNs);
  putLe<std::uint64_t>(m, publishTimeNs);
  putU8(chunk_, static_cast<std::uint8_t>(Op::kMessage));
  putLe<std::uint64_t>(chunk_, m.size() + payload.size());
  chunk_ += m;
  chunk_.append(reinterpret_cast<const char*>(payload.data()), payload.size());
  ++channelSeq_[ch];
  ++channelCounts_[ch];
  if (counters_.messages == 0) {
    messageStart_ = messageEnd_ = logTimeNs;
  }
  messageStart_ = std::min(messageStart_, logTimeNs);
  messageEnd_ = std::max(messageEnd_, logTimeNs);
  ++counters_.messages;
  counters_.bytes += payload.size();
  topicBytes_[std::string(topic)] += payload.size();
  if (chunk_.size() >= options_.chunkBytes) closeChunk();
  return !failed_;
}

void McapWriter::tick(std::uint64_t nowNs) {
  if (chunkOpen_ && nowNs >= chunkStart_ && nowNs - chunkStart_ >= options_.chunkIntervalNs) {
    closeChunk();
  }
}

bool McapWriter::flush() { return closeChunk(); }

bool McapWriter::closeChunk() {
  if (!chunkOpen_) return !failed_;
  chunkOpen_ = false;
  if (failed_) return false;
  const std::uint32_t crc = crc32Update(0, chunk_.data(), chunk_.size());
  std::string_view records = chunk_;
  std::string compression;
  if (options_.zstd) {
    compressed_.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compress(compressed_.data(), compressed_.size(), chunk_.data(),
                                        chunk_.size(), options_.zstdLevel);
    if (!ZSTD_isError(n)) {
      compressed_.resize(n);
      records = compressed_;
      compression = "zstd";
    }
  }
  std::string c;
  putLe<std::uint64_t>(c, chunkStart_);
  putLe<std::uint64_t>(c, chunkEnd_);
  putLe<std::uint64_t>(c, chunk_.size());
  putLe<std::uint32_t>(c, crc);
  putStr(c, compression);
  putLe<std::uint64_t>(c, records.size());
  c.append(records);
  std::string out = recordOf(static_cast<std::uint8_t>(Op::kChunk), c);
  const std::uint64_t chunkOffset = offset_;
  const std::uint64_t chunkLength = out.size();
  std::map<std::uint16_t, std::uint64_t> indexOffsets;
  for (const auto& [ch, entries] : chunkIndex_) {
    indexOffsets[ch] = chunkOffset + out.size();
    std::string mi;
    putLe<std::uint16_t>(mi, ch);
    putLe<std::uint32_t>(mi, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      putLe<std::uint64_t>(mi, t);
      putLe<std::uint64_t>(mi, off);
    }
    out += recordOf(static_cast<std::uint8_t>(Op::kMessageIndex), mi);
  }
  const std::uint64_t indexLength = out.size() - chunkLength;
  const std::uint64_t uncompressedSize = chunk_.size();
  const std::uint64_t compressedSize = records.size();
  chunk_.clear();
  chunkIndex_.clear();
  if (!put(out)) return false;
  std::string ci;
  putLe<std::uint64_t>(ci, chunkStart_);
  putLe<std::uint64_t>(ci, chunkEnd_);
  putLe<std::uint64_t>(ci, chunkOffset);
  putLe<std::uint64_t>(ci, chunkLength);
  std::string offsets;
  for (const auto& [ch, off] : indexOffsets) {
    putLe<std::uint16_t>(offsets, ch);
    putLe<std::uint64_t>(offsets, off);
  }
  putStr(ci, offsets);
  putLe<std::uint64_t>(ci, indexLength);
  putStr(ci, compression);
  putLe<std::uint64_t>(ci, compressedSize);
  putLe<std::uint64_t>(ci, uncompressedSize);
  chunkIndexRecords_.push_back(recordOf(static_cast<std::uint8_t>(Op::kChunkIndex), ci));
  ++counters_.chunks;
  return true;
}

bool McapWriter::writeMetadata(std::string_view name,
                               const std::map<std::string, std::string>& values) {
  if (failed_ || closed_) return false;
  if (!closeChunk()) return false;
  std::string m;
  putStr(m, name);
  putMap(m, values);
  const std::string rec = recordOf(static_cast<std::uint8_t>(Op::kMetadata), m);
  const std::uint64_t at = offset_;
  if (!put(rec)) return false;
  std::string idx;
  putLe<std::uint64_t>(idx, at);
  putLe<std::uint64_t>(idx, rec.size());
  putStr(idx, name);
  metadataIndexRecords_.push_back(recordOf(static_cast<std::uint8_t>(Op::kMetadataIndex), idx));
  ++metadataCount_;
  return true;
}

Status McapWriter::close() {
  if (closed_) return failed_ ? Status(Error{error_}) : Status();
  if (!failed_) {
    closeChunk();
    std::map<std::string, std::string> rec{
        {"messages", std::to_string(counters_.messages)},
        {"frames", std::to_string(counters_.frames)},
        {"frames_lost", std::to_string(counters_.framesLost)},
        {"messages_dropped", std::to_string(counters_.dropped)},
        {"segments", std::to_string(counters_.segments)},
        {"chunks", std::to_string(counters_.chunks)},
        {"compression", options_.zstd ? "zstd" : "none"}};
    for (const auto& [topic, bytes] : topicBytes_) rec["bytes:" + topic] = std::to_string(bytes);
    for (const auto& [k, v] : extra_) rec[k] = v;
    writeMetadata("lightstream.recorder", rec);
  }
  closed_ = true;
  if (!failed_) {
    std::string dataEnd;
    putLe<std::uint32_t>(dataEnd, dataCrc_);
    put(recordOf(static_cast<std::uint8_t>(Op::kDataEnd), dataEnd));
  }
  if (!failed_) {
    const std::uint64_t summaryStart = offset_;
    std::string summary;
    std::string offsets;
    auto group = [&](Op op, const std::vector<std::string>& records) {
      if (records.empty()) return;
      const std::uint64_t start = summaryStart + summary.size();
      for (const std::string& r : records) summary += r;
      std::string so;
      putU8(so, static_cast<std::uint8_t>(op));
      putLe<std::uint64_t>(so, start);
      putLe<std::uint64_t>(so, summaryStart + summary.size() - start);
      offsets += recordOf(static_cast<std::uint8_t>(Op::kSummaryOffset), so);
    };
    group(Op::kSchema, schemaRecords_);
    group(Op::kChannel, channelRecords_);
    std::string st;
    putLe<std::uint64_t>(st, counters_.messages);
    putLe<std::uint16_t>(st, static_cast<std::uint16_t>(schemaRecords_.size()));
    putLe<std::uint32_t>(st, static_cast<std::uint32_t>(channelRecords_.size()));
    putLe<std::uint32_t>(st, 0);  // attachments
    putLe<std::uint32_t>(st, metadataCount_);
    putLe<std::uint32_t>(st, static_cast<std::uint32_t>(counters_.chunks));
    putLe<std::uint64_t>(st, messageStart_);
    putLe<std::uint64_t>(st, messageEnd_);
    std::string counts;
    for (std::size_t ch = 0; ch < channelCounts_.size(); ++ch) {
      putLe<std::uint16_t>(counts, static_cast<std::uint16_t>(ch));
      putLe<std::uint64_t>(counts, channelCounts_[ch]);
    }
    putStr(st, counts);
    group(Op::kStatistics, {recordOf(static_cast<std::uint8_t>(Op::kStatistics), st)});
    group(Op::kChunkIndex, chunkIndexRecords_);
    group(Op::kMetadataIndex, metadataIndexRecords_);
    const std::uint64_t summaryOffsetStart = summaryStart + summary.size();
    summary += offsets;
    std::string footer;
    putU8(footer, static_cast<std::uint8_t>(Op::kFooter));
    putLe<std::uint64_t>(footer, 20);
    putLe<std::uint64_t>(footer, summaryStart);
    putLe<std::uint64_t>(footer, summaryOffsetStart);
    std::uint32_t crc = crc32Update(0, summary.data(), summary.size());
    crc = crc32Update(crc, footer.data(), footer.size());
    putLe<std::uint32_t>(footer, crc);
    summary += footer;
    summary.append(reinterpret_cast<const char*>(kMcapMagic), 8);
    put(summary);
  }
  if (fd_ >= 0) {
    if (::close(fd_) != 0 && !failed_) fail(std::string("close failed (") + std::strerror(errno) + ")");
    fd_ = -1;
  }
  return failed_ ? Status(Error{error_}) : Status();
}

}  // namespace ls::record
