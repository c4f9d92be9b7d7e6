#pragma once
// The generic MCAP layer of ls_record, written from the public specification
// (https://mcap.dev/spec): magic, Header, Schema / Channel records, Message records in Chunks
// (CRC-32 of the uncompressed records, optional zstd), a MessageIndex per channel after each
// chunk, and on close DataEnd (CRC of the data section), the summary (schemas, channels,
// Statistics, ChunkIndex, MetadataIndex), SummaryOffset records and the Footer.
//
// No lightstream types here: a Writer takes schemas, channels and messages by id, a Reader hands
// out every message of a file (through the summary, or by a scan of a truncated one), recover()
// rebuilds a truncated or unclosed file. Failures are ls::Result / ls::Status with an ErrorCode
// (kNotFound, kIoError, kCorrupt, kInvalidArgument). The lightstream layer (ls/record/mcap.h:
// topics, schemas and the stream tracker of a take) is built on this one.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ls/core/result.h"

namespace ls::record::detail {
class Cursor;  // mcap_common.h: bounded little-endian reads of a record
}  // namespace ls::record::detail

namespace ls::mcap {

/// The 8 bytes at both ends of an MCAP file.
inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

/// Record opcodes of the specification.
enum class Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Limits the reader enforces on untrusted files (bounded memory).
inline constexpr std::uint64_t kMaxChunkBytes = 256ull << 20;   ///< compressed or not
inline constexpr std::uint64_t kMaxRecordBytes = 64ull << 20;   ///< any record but a chunk
inline constexpr std::size_t kMaxChannels = 4096;
inline constexpr std::size_t kMaxSchemas = 1024;

/// CRC-32 (ISO-HDLC, as zlib and the specification): crc32Update(0, ...) starts one.
std::uint32_t crc32Update(std::uint32_t crc, const void* data, std::size_t size);

// ---- Writing ----

struct WriterOptions {
  bool zstd = true;
  int zstdLevel = 3;
  std::size_t chunkBytes = 1u << 20;                 ///< close a chunk at this many record bytes
  std::uint64_t chunkIntervalNs = 1'000'000'000;     ///< ... or when it is this old
  std::string profile;                               ///< Header.profile ("": none)
  std::string library;                               ///< Header.library
  /// Called once, with error(), when writing fails.
  std::function<void(const std::string&)> onError;
};

struct WriterCounters {
  std::uint64_t messages = 0;      ///< messages written
  std::uint64_t bytes = 0;         ///< their payload bytes
  std::uint64_t chunks = 0;        ///< chunks written
  std::uint64_t fileBytes = 0;     ///< bytes written to the file
  std::uint64_t dropped = 0;       ///< messages refused (after a write error, or after close)
};

/// The MCAP writer. Not thread-safe. Chunks are closed at options.chunkBytes and at least every
/// chunkIntervalNs of log time (and by tick() while idle); each chunk and its message indexes
/// go to the file in one write loop, so a killed writer loses at most the open chunk. After a
/// write error (disk full, EFBIG) every message is refused (write() false, counted as dropped)
/// and error() says why in one line; what was written before stays readable.
class Writer {
 public:
  /// Creates (truncates) the file and writes magic + Header.
  static Result<std::unique_ptr<Writer>> open(const std::filesystem::path& path,
                                              WriterOptions options = {});
  ~Writer();  ///< close()s
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// A schema (ids from 1; 0 means none); the same name, encoding and data give the same id.
  /// Its record goes into the chunk of the first message of a channel that uses it.
  std::uint16_t addSchema(std::string_view name, std::string_view encoding, std::string_view data);
  /// A channel (ids from 0, in order), its record written ahead of its first message (inside
  /// that chunk: covered by its CRC); nullopt when kMaxChannels exist.
  std::optional<std::uint16_t> addChannel(std::string_view topic, std::uint16_t schemaId,
                                          std::string_view messageEncoding,
                                          const std::map<std::string, std::string>& metadata = {});
  std::optional<std::uint16_t> channelId(std::string_view topic) const;
  std::size_t channelCount() const { return channels_.size(); }

  /// One message of a channel added before; `sequence` unset: the channel's running count.
  bool write(std::uint16_t channel, std::span<const std::uint8_t> data, std::uint64_t logTimeNs,
             std::uint64_t publishTimeNs, std::optional<std::uint32_t> sequence = std::nullopt);
  /// A Metadata record (closes the open chunk first: metadata lives between chunks).
  bool writeMetadata(std::string_view name, const std::map<std::string, std::string>& values);
  /// Closes the open chunk when it is older than chunkIntervalNs at `nowNs` (call while idle).
  void tick(std::uint64_t nowNs);
  /// Writes the open chunk now.
  bool flush();
  /// Open chunk, DataEnd, summary, footer. Idempotent.
  Status close();

  bool failed() const { return failed_; }
  bool closed() const { return closed_; }
  const std::string& error() const { return error_; }
  const WriterCounters& counters() const { return counters_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  struct SchemaState {
    std::string record;
    bool written = false;
  };
  struct ChannelState {
    std::uint16_t schemaId = 0;
    std::string record;
    bool written = false;
    std::uint64_t count = 0;
    std::uint32_t sequence = 0;
  };
  Writer(int fd, std::filesystem::path path, WriterOptions options);
  bool put(const std::string& bytes);  // to the file (one write loop)
  bool closeChunk();
  void fail(std::string why);

  int fd_ = -1;
  std::filesystem::path path_;
  WriterOptions options_;
  bool failed_ = false, closed_ = false;
  std::string error_;
  std::uint64_t offset_ = 0;   // bytes in the file
  std::uint32_t dataCrc_ = 0;  // CRC of the data section so far
  std::vector<SchemaState> schemas_;  // by id - 1
  std::map<std::string, std::uint16_t, std::less<>> schemaIds_;  // name + encoding + data
  std::vector<ChannelState> channels_;  // by id
  std::map<std::string, std::uint16_t, std::less<>> channelIds_;
  // The open chunk.
  std::string chunk_;
  std::uint64_t chunkStart_ = 0, chunkEnd_ = 0;
  bool chunkOpen_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunkIndex_;
  std::string compressed_;
  // Summary material.
  std::vector<std::string> chunkIndexRecords_;
  std::vector<std::string> metadataIndexRecords_;
  std::uint64_t messageStart_ = 0, messageEnd_ = 0;
  std::uint32_t metadataCount_ = 0;
  WriterCounters counters_;
};

// ---- Reading ----

struct Schema {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};
struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schemaId = 0;
  std::string topic, messageEncoding;
  std::map<std::string, std::string> metadata;
};
struct Statistics {
  std::uint64_t messageCount = 0;
  std::uint16_t schemaCount = 0;
  std::uint32_t channelCount = 0, attachmentCount = 0, metadataCount = 0, chunkCount = 0;
  std::uint64_t messageStartTime = 0, messageEndTime = 0;
  std::map<std::uint16_t, std::uint64_t> channelMessageCounts;
};
struct ChunkIndex {
  std::uint64_t messageStartTime = 0, messageEndTime = 0;
  std::uint64_t chunkStartOffset = 0, chunkLength = 0;
  std::map<std::uint16_t, std::uint64_t> messageIndexOffsets;
  std::uint64_t messageIndexLength = 0;
  std::string compression;
  std::uint64_t compressedSize = 0, uncompressedSize = 0;
};
struct Metadata {
  std::string name;
  std::map<std::string, std::string> values;
};

/// One message as the reader hands it out (views valid during the callback only).
struct MessageView {
  const Channel* channel = nullptr;
  std::uint32_t sequence = 0;
  std::uint64_t logTimeNs = 0;
  std::uint64_t publishTimeNs = 0;
  std::span<const std::uint8_t> data;
};

/// A problem the reader found and stepped over (a CRC error names the chunk).
struct Issue {
  std::uint64_t offset = 0;
  std::string message;  ///< one line, e.g. "chunk 3 at byte 1234: CRC mismatch ..."
};

struct ReadOptions {
  bool useSummary = true;  ///< false: always scan the data section (recover does)
  /// Called for every Metadata record met in file order (a scan; from the index otherwise).
  std::function<void(const Metadata&)> onMetadata;
};

/// What a read found.
struct ReadResult {
  bool summaryUsed = false;     ///< chunks were found through the summary's chunk indexes
  bool complete = false;        ///< the file ends with DataEnd, summary and footer intact
  std::uint64_t chunks = 0;     ///< chunks whose messages were handed out
  std::uint64_t badChunks = 0;  ///< chunks skipped (CRC, decompression, malformed)
  std::uint64_t messages = 0;
  std::uint64_t validBytes = 0; ///< end of the last whole record of the data section
  std::vector<Issue> issues;
};

/// The MCAP reader. open() checks the magic and reads the summary when the footer is intact
/// (else the file is scanned when read). Memory is bounded by one chunk (kMaxChunkBytes) plus
/// the summary; truncated or corrupt input never crashes: what is whole is read, what is not is
/// reported in issues.
class Reader {
 public:
  /// An error for a file that cannot be opened, is too short or does not start with the magic.
  static Result<std::unique_ptr<Reader>> open(const std::filesystem::path& path);
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  bool hasSummary() const { return hasSummary_; }
  const std::string& profile() const { return profile_; }
  const std::string& library() const { return library_; }
  /// From the summary (empty before a read when the file has none; a read fills channels).
  const std::map<std::uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }
  const std::optional<Statistics>& statistics() const { return statistics_; }
  const std::vector<ChunkIndex>& chunkIndexes() const { return chunkIndexes_; }
  /// Metadata records: from the summary's index, or found by a read.
  const std::vector<Metadata>& metadata() const { return metadata_; }
  /// Problems met while opening (a bad summary CRC: the file is then scanned).
  const std::vector<Issue>& openIssues() const { return openIssues_; }
  std::uint64_t fileSize() const { return size_; }

  /// Every message in file order. `onMessage` returning false stops the read.
  ReadResult read(const std::function<bool(const MessageView&)>& onMessage,
                      ReadOptions options = {});

 private:
  Reader() = default;
  bool readAt(std::uint64_t offset, void* out, std::size_t size);
  void readSummary();
  // `resync`: a candidate found by searching damaged bytes: it must carry a CRC that holds,
  // and a candidate that fails is not reported.
  bool chunkMessages(std::uint64_t offset, std::uint64_t index, ReadResult& result,
                     const std::function<bool(const MessageView&)>& onMessage, bool& stop,
                     bool resync = false);
  // The next offset >= from that starts a plausible chunk record, or nullopt.
  std::optional<std::uint64_t> nextChunkCandidate(std::uint64_t from);
  void scanMetadataFromSummary(std::uint64_t offset, std::uint64_t length);
  // A Schema or Channel record (`op`) taken into the maps; false for any other record.
  bool takeDefinition(std::uint8_t op, record::detail::Cursor& body);

  int fd_ = -1;
  std::uint64_t size_ = 0;
  std::string profile_, library_;
  bool hasSummary_ = false;
  std::uint64_t dataEnd_ = 0;  // start of DataEnd (summary known)
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::optional<Statistics> statistics_;
  std::vector<ChunkIndex> chunkIndexes_;
  std::vector<Metadata> metadata_;
  std::vector<Issue> openIssues_;
  std::string buffer_, uncompressed_;
};

/// What recover() did.
struct RecoverReport {
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;
  std::uint64_t badChunks = 0;
  std::uint64_t lostBytes = 0;  ///< file bytes after the last whole record
  std::vector<Issue> issues;
};

/// What a layer above adds to a recovery.
struct RecoverHooks {
  /// A Metadata record of the input: copied when this returns true (unset: every one).
  std::function<bool(const Metadata&)> keepMetadata;
  /// Every message copied, in file order.
  std::function<void(const MessageView&)> onMessage;
  /// Before the output is closed (e.g. to add a metadata record of its own).
  std::function<void(Writer&, const RecoverReport&)> beforeClose;
};

/// Rebuilds a truncated, unclosed or damaged file: every message of every whole chunk (in file
/// order, with its schema and channel), the metadata found, then a new summary.
Result<RecoverReport> recover(const std::filesystem::path& in, const std::filesystem::path& out,
                              WriterOptions options = {}, const RecoverHooks& hooks = {});

}  // namespace ls::mcap
