// Reader and recover(): see mcap.h. Every length read from the file is checked against
// what is left of the file or of its record before anything is allocated or read.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <zstd.h>

#include "ls/record/mcap_file.h"
#include "mcap_common.h"

namespace ls::mcap {

using namespace record::detail;

namespace {

constexpr std::size_t kMaxMetadataRecords = 1u << 20;
constexpr std::size_t kMaxIssues = 1000;

std::string hex32(std::uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%08x", v);
  return b;
}

bool parseSchema(Cursor& c, Schema& s) {
  s.id = c.get<std::uint16_t>();
  s.name = c.str();
  s.encoding = c.str();
  s.data = std::string(c.bytes(c.get<std::uint32_t>()));
  return c.ok() && s.id != 0;
}

bool parseChannel(Cursor& c, Channel& ch) {
  ch.id = c.get<std::uint16_t>();
  ch.schemaId = c.get<std::uint16_t>();
  ch.topic = c.str();
  ch.messageEncoding = c.str();
  ch.metadata = c.strMap();
  return c.ok();
}

bool parseMetadata(Cursor& c, Metadata& m) {
  m.name = c.str();
  m.values = c.strMap();
  return c.ok();
}

}  // namespace

Result<std::unique_ptr<Reader>> Reader::open(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    return makeError(e == ENOENT ? ErrorCode::kNotFound : ErrorCode::kIoError,
                     path.string() + ": cannot open (" + std::strerror(e) + ")");
  }
  std::unique_ptr<Reader> r(new Reader());
  r->fd_ = fd;
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    return makeError(ErrorCode::kInvalidArgument, path.string() + ": not a regular file");
  }
  r->size_ = static_cast<std::uint64_t>(st.st_size);
  std::uint8_t magic[8];
  if (r->size_ < 8 || !r->readAt(0, magic, 8) || std::memcmp(magic, kMagic, 8) != 0) {
    return makeError(ErrorCode::kCorrupt,
                     path.string() + ": not an MCAP file (it does not start with the MCAP magic)");
  }
  // Header (a truncated one leaves profile and library empty).
  std::uint8_t head[9];
  if (r->readAt(8, head, 9) && head[0] == static_cast<std::uint8_t>(Op::kHeader)) {
    Cursor hc(head + 1, 8);
    const auto len = hc.get<std::uint64_t>();
    if (len <= kMaxRecordBytes && len <= r->size_ - 17) {
      std::string body(static_cast<std::size_t>(len), '\0');
      if (r->readAt(17, body.data(), body.size())) {
        Cursor c(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());
        r->profile_ = c.str();
        r->library_ = c.str();
      }
    }
  }
  r->readSummary();
  return r;
}

Reader::~Reader() {
  if (fd_ >= 0) ::close(fd_);
}

bool Reader::takeDefinition(std::uint8_t op, Cursor& b) {
  if (op == static_cast<std::uint8_t>(Op::kSchema)) {
    Schema s;
    if (parseSchema(b, s) && schemas_.size() < kMaxSchemas) schemas_[s.id] = std::move(s);
    return true;
  }
  if (op == static_cast<std::uint8_t>(Op::kChannel)) {
    Channel ch;
    if (parseChannel(b, ch) && channels_.size() < kMaxChannels) channels_[ch.id] = std::move(ch);
    return true;
  }
  return false;
}

bool Reader::readAt(std::uint64_t offset, void* out, std::size_t size) {
  if (offset > size_ || size > size_ - offset) return false;
  auto* p = static_cast<char*>(out);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd_, p + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

void Reader::readSummary() {
  constexpr std::uint64_t kFooterBytes = 1 + 8 + 20;
  if (size_ < 8 + 9 + 13 + kFooterBytes + 8) return;
  std::uint8_t tail[kFooterBytes + 8];
  if (!readAt(size_ - sizeof tail, tail, sizeof tail)) return;
  if (std::memcmp(tail + kFooterBytes, kMagic, 8) != 0) return;  // not closed
  Cursor f(tail, kFooterBytes);
  if (f.get<std::uint8_t>() != static_cast<std::uint8_t>(Op::kFooter) ||
      f.get<std::uint64_t>() != 20) {
    return;
  }
  const auto summaryStart = f.get<std::uint64_t>();
  const auto summaryOffsetStart = f.get<std::uint64_t>();
  const auto summaryCrc = f.get<std::uint32_t>();
  const std::uint64_t footerStart = size_ - sizeof tail;
  if (summaryStart == 0) return;  // closed without a summary: scan
  auto issue = [&](std::string m) { openIssues_.push_back({summaryStart, std::move(m)}); };
  if (summaryStart < 8 + 13 || summaryStart > footerStart ||
      footerStart - summaryStart > kMaxRecordBytes * 4 ||
      (summaryOffsetStart != 0 &&
       (summaryOffsetStart < summaryStart || summaryOffsetStart > footerStart))) {
    issue("footer: summary offsets outside the file; scanning instead");
    return;
  }
  std::string summary(static_cast<std::size_t>(footerStart - summaryStart), '\0');
  if (!readAt(summaryStart, summary.data(), summary.size())) return;
  if (summaryCrc != 0) {
    std::uint32_t crc = crc32Update(0, summary.data(), summary.size());
    crc = crc32Update(crc, tail, 1 + 8 + 16);
    if (crc != summaryCrc) {
      issue("summary: CRC mismatch (stored " + hex32(summaryCrc) + ", computed " + hex32(crc) +
            "); scanning instead");
      return;
    }
  }
  std::uint8_t de[13];
  if (!readAt(summaryStart - 13, de, 13) || de[0] != static_cast<std::uint8_t>(Op::kDataEnd)) {
    issue("summary: no DataEnd record before it; scanning instead");
    return;
  }
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::optional<Statistics> stats;
  std::vector<ChunkIndex> chunks;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> metaIndex;
  Cursor c(reinterpret_cast<const std::uint8_t*>(summary.data()), summary.size());
  bool bad = false;
  while (c.ok() && c.left() >= 9 && !bad) {  // every record consumes >= 9 bytes
    const auto op = c.get<std::uint8_t>();
    const auto len = c.get<std::uint64_t>();
    const std::string_view body = c.bytes(len);
    if (!c.ok()) {
      bad = true;
      break;
    }
    Cursor r(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());
    switch (static_cast<Op>(op)) {
      case Op::kSchema: {
        Schema s;
        if (!parseSchema(r, s) || schemas.size() >= kMaxSchemas) bad = true;
        else schemas[s.id] = std::move(s);
        break;
      }
      case Op::kChannel: {
        Channel ch;
        if (!parseChannel(r, ch) || channels.size() >= kMaxChannels) bad = true;
        else channels[ch.id] = std::move(ch);
        break;
      }
      case Op::kStatistics: {
        Statistics s;
        s.messageCount = r.get<std::uint64_t>();
        s.schemaCount = r.get<std::uint16_t>();
        s.channelCount = r.get<std::uint32_t>();
        s.attachmentCount = r.get<std::uint32_t>();
        s.metadataCount = r.get<std::uint32_t>();
        s.chunkCount = r.get<std::uint32_t>();
        s.messageStartTime = r.get<std::uint64_t>();
        s.messageEndTime = r.get<std::uint64_t>();
        s.channelMessageCounts = r.u16u64Map();
        if (!r.ok()) bad = true;
        else stats = std::move(s);
        break;
      }
      case Op::kChunkIndex: {
        ChunkIndex ci;
        ci.messageStartTime = r.get<std::uint64_t>();
        ci.messageEndTime = r.get<std::uint64_t>();
        ci.chunkStartOffset = r.get<std::uint64_t>();
        ci.chunkLength = r.get<std::uint64_t>();
        ci.messageIndexOffsets = r.u16u64Map();
        ci.messageIndexLength = r.get<std::uint64_t>();
        ci.compression = r.str();
        ci.compressedSize = r.get<std::uint64_t>();
        ci.uncompressedSize = r.get<std::uint64_t>();
        if (!r.ok() || ci.chunkStartOffset < 8 ||
            ci.chunkStartOffset > summaryStart || ci.chunkLength > summaryStart - ci.chunkStartOffset) {
          bad = true;
        } else {
          chunks.push_back(std::move(ci));
        }
        break;
      }
      case Op::kMetadataIndex: {
        const auto off = r.get<std::uint64_t>();
        const auto mlen = r.get<std::uint64_t>();
        (void)r.str();
        if (!r.ok() || off > summaryStart || mlen > summaryStart - off ||
            metaIndex.size() >= kMaxMetadataRecords) {
          bad = true;
        } else {
          metaIndex.emplace_back(off, mlen);
        }
        break;
      }
      default: break;  // summary offsets, attachment indexes: not needed
    }
  }
  if (bad || !c.ok()) {
    issue("summary: malformed; scanning instead");
    return;
  }
  std::sort(chunks.begin(), chunks.end(), [](const ChunkIndex& a, const ChunkIndex& b) {
    return a.chunkStartOffset < b.chunkStartOffset;
  });
  hasSummary_ = true;
  dataEnd_ = summaryStart - 13;
  schemas_ = std::move(schemas);
  channels_ = std::move(channels);
  statistics_ = std::move(stats);
  chunkIndexes_ = std::move(chunks);
  for (const auto& [off, len] : metaIndex) scanMetadataFromSummary(off, len);
}

void Reader::scanMetadataFromSummary(std::uint64_t offset, std::uint64_t length) {
  if (length < 9 || length > kMaxRecordBytes) return;
  std::string rec(static_cast<std::size_t>(length), '\0');
  if (!readAt(offset, rec.data(), rec.size())) return;
  Cursor c(reinterpret_cast<const std::uint8_t*>(rec.data()), rec.size());
  if (c.get<std::uint8_t>() != static_cast<std::uint8_t>(Op::kMetadata)) return;
  const std::string_view body = c.bytes(c.get<std::uint64_t>());
  Cursor b(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());
  Metadata m;
  if (c.ok() && parseMetadata(b, m)) metadata_.push_back(std::move(m));
}

bool Reader::chunkMessages(std::uint64_t offset, std::uint64_t index, ReadResult& result,
                               const std::function<bool(const MessageView&)>& onMessage,
                               bool& stop, bool resync) {
  auto issue = [&](std::string m) {
    if (resync) return false;
    if (result.issues.size() < kMaxIssues) {
      result.issues.push_back({offset, "chunk " + std::to_string(index) + " at byte " +
                                           std::to_string(offset) + ": " + std::move(m)});
    }
    ++result.badChunks;
    return false;
  };
  std::uint8_t head[9];
  if (!readAt(offset, head, 9)) return issue("truncated");
  Cursor h(head, 9);
  if (h.get<std::uint8_t>() != static_cast<std::uint8_t>(Op::kChunk)) return issue("not a chunk record");
  const auto len = h.get<std::uint64_t>();
  if (len > kMaxChunkBytes) return issue("larger than the reader's limit");
  if (len > size_ - offset - 9) return issue("truncated");
  buffer_.resize(static_cast<std::size_t>(len));
  if (!readAt(offset + 9, buffer_.data(), buffer_.size())) return issue("read failed");
  Cursor c(reinterpret_cast<const std::uint8_t*>(buffer_.data()), buffer_.size());
  c.get<std::uint64_t>();
  c.get<std::uint64_t>();
  const auto uncompressedSize = c.get<std::uint64_t>();
  const auto crc = c.get<std::uint32_t>();
  const std::string compression = c.str();
  const auto recordsLen = c.get<std::uint64_t>();
  const std::string_view stored = c.bytes(recordsLen);
  if (!c.ok()) return issue("malformed chunk header");
  if (uncompressedSize > kMaxChunkBytes) return issue("uncompressed size over the reader's limit");
  std::string_view records;
  if (compression.empty()) {
    if (stored.size() != uncompressedSize) return issue("size does not match its header");
    records = stored;
  } else if (compression == "zstd") {
    uncompressed_.resize(static_cast<std::size_t>(uncompressedSize));
    const std::size_t n = ZSTD_decompress(uncompressed_.data(), uncompressed_.size(),
                                          stored.data(), stored.size());
    if (ZSTD_isError(n)) return issue(std::string("zstd: ") + ZSTD_getErrorName(n));
    if (n != uncompressedSize) return issue("zstd: decompressed size does not match its header");
    records = uncompressed_;
  } else {
    return issue("unsupported compression '" + compression + "'");
  }
  if (resync && crc == 0) return issue("no CRC");
  if (crc != 0) {
    const std::uint32_t got = crc32Update(0, records.data(), records.size());
    if (got != crc) {
      return issue("CRC mismatch (stored " + hex32(crc) + ", computed " + hex32(got) +
                   "); its messages are skipped");
    }
  }
  // Two passes: the framing of every record is checked before any message is handed out.
  for (int pass = 0; pass < 2; ++pass) {
    Cursor r(reinterpret_cast<const std::uint8_t*>(records.data()), records.size());
    while (r.left() > 0) {  // every record consumes >= 9 bytes or fails
      const auto op = r.get<std::uint8_t>();
      const auto rlen = r.get<std::uint64_t>();
      const std::string_view body = r.bytes(rlen);
      if (!r.ok()) return issue("malformed record inside");
      if (pass == 0) continue;
      Cursor b(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());
      if (takeDefinition(op, b)) {
      } else if (op == static_cast<std::uint8_t>(Op::kMessage)) {
        MessageView m;
        const auto ch = b.get<std::uint16_t>();
        m.sequence = b.get<std::uint32_t>();
        m.logTimeNs = b.get<std::uint64_t>();
        m.publishTimeNs = b.get<std::uint64_t>();
        if (!b.ok()) continue;
        auto it = channels_.find(ch);
        if (it == channels_.end()) {
          if (result.issues.size() < kMaxIssues) {
            result.issues.push_back({offset, "chunk " + std::to_string(index) +
                                                 ": message on unknown channel " +
                                                 std::to_string(ch)});
          }
          continue;
        }
        m.channel = &it->second;
        m.data = {b.here(), b.left()};
        ++result.messages;
        if (!onMessage(m)) {
          stop = true;
          break;
        }
      }
    }
  }
  ++result.chunks;
  return true;
}

std::optional<std::uint64_t> Reader::nextChunkCandidate(std::uint64_t from) {
  // A chunk record: opcode 6, a length that fits, a header whose compression is "" or "zstd"
  // and whose records length closes the record exactly. Searched in 1 MiB windows.
  constexpr std::size_t kWindow = 1u << 20;
  constexpr std::uint64_t kHead = 9 + 8 + 8 + 8 + 4 + 4;
  std::string window;
  for (std::uint64_t base = from; base + kHead <= size_; base += kWindow) {
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(kWindow + kHead + 12, size_ - base));
    window.resize(n);
    if (!readAt(base, window.data(), n)) return std::nullopt;
    for (std::size_t i = 0; i < std::min(kWindow, n) && i + kHead <= n; ++i) {
      if (static_cast<std::uint8_t>(window[i]) != static_cast<std::uint8_t>(Op::kChunk)) continue;
      Cursor c(reinterpret_cast<const std::uint8_t*>(window.data()) + i + 1, n - i - 1);
      const auto len = c.get<std::uint64_t>();
      const std::uint64_t at = base + i;
      if (len > kMaxChunkBytes || len > size_ - at - 9 || len < kHead - 9 + 8) continue;
      c.get<std::uint64_t>();
      c.get<std::uint64_t>();
      const auto uncompressed = c.get<std::uint64_t>();
      c.get<std::uint32_t>();
      const auto compLen = c.get<std::uint32_t>();
      if (!c.ok() || uncompressed > kMaxChunkBytes || (compLen != 0 && compLen != 4)) continue;
      const std::uint64_t fixed = 8 + 8 + 8 + 4 + 4 + compLen + 8;
      if (len < fixed) continue;
      if (compLen == 4) {
        const std::string_view name = c.bytes(4);
        if (!c.ok() || name != "zstd") continue;
      }
      const auto recordsLen = c.get<std::uint64_t>();
      if (!c.ok() || recordsLen != len - fixed) continue;
      return at;
    }
  }
  return std::nullopt;
}

ReadResult Reader::read(const std::function<bool(const MessageView&)>& onMessage,
                                ReadOptions options) {
  ReadResult result;
  bool stop = false;
  if (hasSummary_ && options.useSummary) {
    result.summaryUsed = true;
    std::uint64_t i = 0;
    for (const ChunkIndex& ci : chunkIndexes_) {
      chunkMessages(ci.chunkStartOffset, i++, result, onMessage, stop);
      if (stop) break;
    }
    if (options.onMetadata) {
      for (const Metadata& m : metadata_) options.onMetadata(m);
    }
    result.complete = true;
    result.validBytes = size_;
    return result;
  }
  // Scan the data section record by record (no summary, or asked to).
  metadata_.clear();
  std::uint64_t pos = 8;
  std::uint64_t chunkNo = 0;
  bool dataEnd = false;
  auto issue = [&](std::uint64_t at, std::string m) {
    if (result.issues.size() < kMaxIssues) result.issues.push_back({at, std::move(m)});
  };
  while (!stop && pos < size_) {  // every step advances pos by >= 9 or ends the loop
    std::uint8_t head[9];
    if (!readAt(pos, head, 9)) {
      issue(pos, "truncated record header at byte " + std::to_string(pos) + " (file ends)");
      break;
    }
    Cursor h(head, 9);
    const auto op = h.get<std::uint8_t>();
    const auto len = h.get<std::uint64_t>();
    if (len > size_ - pos - 9 || op == 0 || op > static_cast<std::uint8_t>(Op::kDataEnd)) {
      issue(pos, (op == 0 || op > static_cast<std::uint8_t>(Op::kDataEnd)
                      ? "unknown record (opcode " + std::to_string(op) + ") at byte "
                      : "truncated record (opcode " + std::to_string(op) + ") at byte ") +
                     std::to_string(pos) + ": searching the rest of the file for whole chunks");
      // Damage or truncation: search for the next whole chunk whose CRC holds; the scan goes
      // on record by record after it. Every candidate moves the search forward.
      bool found = false;
      std::uint64_t from = pos + 1;
      while (!stop) {
        const std::optional<std::uint64_t> at = nextChunkCandidate(from);
        if (!at) break;
        if (chunkMessages(*at, chunkNo, result, onMessage, stop, true)) {
          ++chunkNo;
          std::uint8_t h2[9];
          (void)readAt(*at, h2, 9);
          Cursor hc(h2 + 1, 8);
          pos = *at + 9 + hc.get<std::uint64_t>();
          result.validBytes = pos;
          found = true;
          break;
        }
        from = *at + 1;
      }
      if (!found) break;
      continue;
    }
    const std::uint64_t next = pos + 9 + len;
    switch (static_cast<Op>(op)) {
      case Op::kChunk:
        chunkMessages(pos, chunkNo++, result, onMessage, stop);
        break;
      case Op::kSchema:
      case Op::kChannel:
      case Op::kMetadata:
      case Op::kMessage: {
        if (len > kMaxRecordBytes) {
          issue(pos, "record at byte " + std::to_string(pos) + " over the reader's limit");
          break;
        }
        buffer_.resize(static_cast<std::size_t>(len));
        if (!readAt(pos + 9, buffer_.data(), buffer_.size())) break;
        Cursor b(reinterpret_cast<const std::uint8_t*>(buffer_.data()), buffer_.size());
        if (takeDefinition(op, b)) {
        } else if (op == static_cast<std::uint8_t>(Op::kMetadata)) {
          Metadata m;
          if (parseMetadata(b, m) && metadata_.size() < kMaxMetadataRecords) {
            if (options.onMetadata) options.onMetadata(m);
            metadata_.push_back(std::move(m));
          }
        } else {
          MessageView m;
          const auto ch = b.get<std::uint16_t>();
          m.sequence = b.get<std::uint32_t>();
          m.logTimeNs = b.get<std::uint64_t>();
          m.publishTimeNs = b.get<std::uint64_t>();
          auto it = channels_.find(ch);
          if (b.ok() && it != channels_.end()) {
            m.channel = &it->second;
            m.data = {b.here(), b.left()};
            ++result.messages;
            if (!onMessage(m)) stop = true;
          }
        }
        break;
      }
      case Op::kDataEnd: dataEnd = true; break;
      case Op::kFooter: dataEnd = true; break;
      default: break;  // header, message indexes, attachments, ...: skipped
    }
    pos = next;
    result.validBytes = dataEnd ? size_ : pos;  // after DataEnd: the summary is not data
    if (dataEnd) break;
  }
  result.complete = dataEnd && hasSummary_;
  return result;
}

// ---- recover ----

Result<RecoverReport> recover(const std::filesystem::path& in, const std::filesystem::path& out,
                              WriterOptions options, const RecoverHooks& hooks) {
  std::error_code ec;
  if (std::filesystem::exists(out, ec) && std::filesystem::equivalent(in, out, ec)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "recover: the output must be another file than the input");
  }
  Result<std::unique_ptr<Reader>> opened = Reader::open(in);
  if (!opened) return opened.status();
  Reader& reader = *opened.value();
  Result<std::unique_ptr<Writer>> made = Writer::open(out, std::move(options));
  if (!made) return made.status();
  Writer& writer = *made.value();
  RecoverReport report;
  ReadOptions ro;
  ro.useSummary = false;
  ro.onMetadata = [&](const Metadata& m) {
    if (!hooks.keepMetadata || hooks.keepMetadata(m)) writer.writeMetadata(m.name, m.values);
  };
  // Output channels by input channel id, made at a channel's first message with its schema.
  std::map<std::uint16_t, std::optional<std::uint16_t>> channels;
  const ReadResult r = reader.read(
      [&](const MessageView& m) {
        auto it = channels.find(m.channel->id);
        if (it == channels.end()) {
          std::uint16_t schemaId = 0;
          if (auto s = reader.schemas().find(m.channel->schemaId); s != reader.schemas().end()) {
            schemaId = writer.addSchema(s->second.name, s->second.encoding, s->second.data);
          }
          it = channels.emplace(m.channel->id, writer.addChannel(m.channel->topic, schemaId,
                                                                m.channel->messageEncoding,
                                                                m.channel->metadata)).first;
        }
        if (it->second) {
          writer.write(*it->second, m.data, m.logTimeNs, m.publishTimeNs, m.sequence);
          if (hooks.onMessage) hooks.onMessage(m);
        }
        return !writer.failed();
      },
      ro);
  report.messages = r.messages;
  report.chunks = r.chunks;
  report.badChunks = r.badChunks;
  report.lostBytes = reader.fileSize() - r.validBytes;
  report.issues = r.issues;
  if (hooks.beforeClose) hooks.beforeClose(writer, report);
  if (Status st = writer.close(); !st) return makeError(st.code(), st.error());
  return report;
}

}  // namespace ls::mcap
