// mcap::Writer: see mcap_file.h. Records are built in memory and each chunk (with its message
// indexes) goes to the file in one write loop, so the file on disk always ends at a record
// boundary unless the disk failed mid-write (then the reader sees a truncated last record).
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>

#include <zstd.h>

#include "ls/record/mcap_file.h"
#include "mcap_common.h"

namespace ls::mcap {

using namespace record::detail;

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

// ---- Writer ----

Result<std::unique_ptr<Writer>> Writer::open(const std::filesystem::path& path,
                                             WriterOptions options) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int e = errno;
    return makeError(e == ENOENT ? ErrorCode::kNotFound : ErrorCode::kIoError,
                     path.string() + ": cannot create (" + std::strerror(e) + ")");
  }
  if (options.chunkBytes == 0) options.chunkBytes = 1;
  std::unique_ptr<Writer> w(new Writer(fd, path, std::move(options)));
  std::string head(reinterpret_cast<const char*>(kMagic), 8);
  std::string header;
  putStr(header, w->options_.profile);
  putStr(header, w->options_.library);
  head += recordOf(static_cast<std::uint8_t>(Op::kHeader), header);
  if (!w->put(head)) return makeError(ErrorCode::kIoError, w->error());
  return w;
}

Writer::Writer(int fd, std::filesystem::path path, WriterOptions options)
    : fd_(fd), path_(std::move(path)), options_(std::move(options)) {}

Writer::~Writer() { (void)close(); }

void Writer::fail(std::string why) {
  if (failed_) return;
  failed_ = true;
  error_ = path_.string() + ": " + why;
  if (options_.onError) options_.onError(error_);
}

bool Writer::put(const std::string& bytes) {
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

std::uint16_t Writer::addSchema(std::string_view name, std::string_view encoding,
                                std::string_view data) {
  std::string key;
  putStr(key, name);
  putStr(key, encoding);
  key.append(data);
  if (auto it = schemaIds_.find(key); it != schemaIds_.end()) return it->second;
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);  // 0 means "no schema"
  std::string s;
  putLe<std::uint16_t>(s, id);
  putStr(s, name);
  putStr(s, encoding);
  putStr(s, data);
  schemas_.push_back({recordOf(static_cast<std::uint8_t>(Op::kSchema), s), false});
  schemaIds_.emplace(std::move(key), id);
  return id;
}

std::optional<std::uint16_t> Writer::addChannel(std::string_view topic, std::uint16_t schemaId,
                                                std::string_view messageEncoding,
                                                const std::map<std::string, std::string>& metadata) {
  if (auto it = channelIds_.find(topic); it != channelIds_.end()) return it->second;
  if (channels_.size() >= kMaxChannels || schemaId > schemas_.size()) return std::nullopt;
  const auto id = static_cast<std::uint16_t>(channels_.size());
  std::string c;
  putLe<std::uint16_t>(c, id);
  putLe<std::uint16_t>(c, schemaId);
  putStr(c, topic);
  putStr(c, messageEncoding);
  putMap(c, metadata);
  ChannelState st;
  st.schemaId = schemaId;
  st.record = recordOf(static_cast<std::uint8_t>(Op::kChannel), c);
  channels_.push_back(std::move(st));
  channelIds_.emplace(std::string(topic), id);
  return id;
}

std::optional<std::uint16_t> Writer::channelId(std::string_view topic) const {
  if (auto it = channelIds_.find(topic); it != channelIds_.end()) return it->second;
  return std::nullopt;
}

bool Writer::write(std::uint16_t channel, std::span<const std::uint8_t> data,
                   std::uint64_t logTimeNs, std::uint64_t publishTimeNs,
                   std::optional<std::uint32_t> sequence) {
  if (failed_ || closed_ || channel >= channels_.size()) {
    ++counters_.dropped;
    return false;
  }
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
  ChannelState& ch = channels_[channel];
  if (!ch.written) {
    // Into the chunk that holds the channel's first message, ahead of it: covered by the
    // chunk's CRC, so damage can hide a channel (its messages are then skipped) but never
    // rename one.
    if (ch.schemaId != 0 && !schemas_[ch.schemaId - 1].written) {
      chunk_ += schemas_[ch.schemaId - 1].record;
      schemas_[ch.schemaId - 1].written = true;
    }
    chunk_ += ch.record;
    ch.written = true;
  }
  chunkStart_ = std::min(chunkStart_, logTimeNs);
  chunkEnd_ = std::max(chunkEnd_, logTimeNs);
  chunkIndex_[channel].emplace_back(logTimeNs, chunk_.size());
  std::string m;
  putLe<std::uint16_t>(m, channel);
  putLe<std::uint32_t>(m, sequence.value_or(ch.sequence));
  putLe<std::uint64_t>(m, logTimeNs);
  putLe<std::uint64_t>(m, publishTimeNs);
  putU8(chunk_, static_cast<std::uint8_t>(Op::kMessage));
  putLe<std::uint64_t>(chunk_, m.size() + data.size());
  chunk_ += m;
  chunk_.append(reinterpret_cast<const char*>(data.data()), data.size());
  ++ch.sequence;
  ++ch.count;
  if (counters_.messages == 0) messageStart_ = messageEnd_ = logTimeNs;
  messageStart_ = std::min(messageStart_, logTimeNs);
  messageEnd_ = std::max(messageEnd_, logTimeNs);
  ++counters_.messages;
  counters_.bytes += data.size();
  if (chunk_.size() >= options_.chunkBytes) closeChunk();
  return !failed_;
}

void Writer::tick(std::uint64_t nowNs) {
  if (chunkOpen_ && nowNs >= chunkStart_ && nowNs - chunkStart_ >= options_.chunkIntervalNs) {
    closeChunk();
  }
}

bool Writer::flush() { return closeChunk(); }

bool Writer::closeChunk() {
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

bool Writer::writeMetadata(std::string_view name,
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

Status Writer::close() {
  if (closed_) return failed_ ? Status(makeError(ErrorCode::kIoError, error_)) : Status();
  if (!failed_) closeChunk();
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
    std::vector<std::string> schemaRecords, channelRecords;
    for (const SchemaState& s : schemas_) schemaRecords.push_back(s.record);
    for (const ChannelState& c : channels_) channelRecords.push_back(c.record);
    group(Op::kSchema, schemaRecords);
    group(Op::kChannel, channelRecords);
    std::string st;
    putLe<std::uint64_t>(st, counters_.messages);
    putLe<std::uint16_t>(st, static_cast<std::uint16_t>(schemaRecords.size()));
    putLe<std::uint32_t>(st, static_cast<std::uint32_t>(channelRecords.size()));
    putLe<std::uint32_t>(st, 0);  // attachments
    putLe<std::uint32_t>(st, metadataCount_);
    putLe<std::uint32_t>(st, static_cast<std::uint32_t>(counters_.chunks));
    putLe<std::uint64_t>(st, messageStart_);
    putLe<std::uint64_t>(st, messageEnd_);
    std::string counts;
    for (std::size_t ch = 0; ch < channels_.size(); ++ch) {
      putLe<std::uint16_t>(counts, static_cast<std::uint16_t>(ch));
      putLe<std::uint64_t>(counts, channels_[ch].count);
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
    summary.append(reinterpret_cast<const char*>(kMagic), 8);
    put(summary);
  }
  if (fd_ >= 0) {
    if (::close(fd_) != 0 && !failed_) fail(std::string("close failed (") + std::strerror(errno) + ")");
    fd_ = -1;
  }
  return failed_ ? Status(makeError(ErrorCode::kIoError, error_)) : Status();
}

}  // namespace ls::mcap
