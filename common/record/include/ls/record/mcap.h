#pragma once
// MCAP recordings of a light stream, written and read from the public MCAP specification
// (https://mcap.dev/spec): magic, Header, Schema / Channel records, Message records in Chunks
// (CRC-32 of the uncompressed records, optional zstd), a MessageIndex per channel after each
// chunk, and on close DataEnd (CRC of the data section), the summary (schemas, channels,
// Statistics, ChunkIndex, MetadataIndex), SummaryOffset records and the Footer.
//
// A recording is the stream itself: one channel per wire topic (message encoding "protobuf"),
// whose schema is the lightstream.v1 message of the topic's kind (LightFrame, StreamInfo,
// Heartbeat, Stats) with the schema's FileDescriptorSet built at run time from the compiled-in
// descriptor (LightFrame::descriptor()->file(), imports first), so it always matches the code.
// log_time is when the recorder took the message (its monotonic clock, the sink's logTimeNs);
// publish_time is the frame's capture time for a layer, the payload's publish time for a
// heartbeat or Stats, else the log time.
//
// Chunks are closed at a size limit and at least every chunkIntervalNs of log time (and by
// tick() while idle), each written to the file with one write(2), so a killed recorder loses
// at most the open chunk: the file is then readable by a scan and by recover().
// Metadata records: "lightstream.segment" when a stream (re)starts (first StreamInfo, a
// changed StreamInfo, a sequence going back) and "lightstream.recorder" on close (counts,
// frames lost to sequence gaps, messages the sink could not write).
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
#include "ls/wire/sink.h"

namespace ls::record {

/// The 8 bytes at both ends of an MCAP file.
inline constexpr std::uint8_t kMcapMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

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

/// The lightstream.v1 FileDescriptorSet (serialised), as stored in every Schema record.
const std::string& lightstreamDescriptorSet();
/// "lightstream.v1.LightFrame" / StreamInfo / Heartbeat / Stats for a topic ("" for another).
std::string schemaNameForTopic(std::string_view topic);
/// The publish time of a payload as the writer stores it (see above); nullopt when the payload
/// has none that can be read (then the log time is used).
std::optional<std::uint64_t> payloadTimeNs(std::string_view topic,
                                           std::span<const std::uint8_t> payload);

/// Follows the streams in a sequence of messages as the recorder and `inspect` see them: a new
/// segment at a stream's first StreamInfo, a changed StreamInfo, or a layer-0 sequence going
/// back; frames lost = the gaps of layer-0 sequence numbers within a segment (a repeated
/// sequence, e.g. a publisher's last-value re-send, is neither). A frame without layer 0 (a
/// stream of light levels only, or a take of one level) is counted on its first level message.
class StreamTracker {
 public:
  /// One message; the reason when it starts a segment ("first StreamInfo", ...).
  std::optional<std::string> feed(std::string_view topic, std::span<const std::uint8_t> payload);
  std::uint64_t frames() const { return frames_; }        ///< layer-0 (or level) frames
  std::uint64_t framesLost() const { return lost_; }
  std::uint64_t gaps() const { return gaps_; }            ///< places where frames were lost
  std::uint64_t segments() const { return segments_; }

 private:
  std::map<std::string, std::string, std::less<>> lastInfo_;
  std::map<std::string, std::uint64_t, std::less<>> lastSequence_;
  std::uint64_t frames_ = 0, lost_ = 0, gaps_ = 0, segments_ = 0;
};

struct McapWriterOptions {
  bool zstd = true;
  int zstdLevel = 3;
  std::size_t chunkBytes = 1u << 20;                 ///< close a chunk at this many record bytes
  std::uint64_t chunkIntervalNs = 1'000'000'000;     ///< ... or when it is this old
  std::string library = "lightstream";               ///< Header.library
  bool trackSegments = true;                         ///< write lightstream.segment metadata
  /// Called once, with error(), when writing fails (serve logs it; recording stops).
  std::function<void(const std::string&)> onError;
};

struct McapWriterCounters {
  std::uint64_t messages = 0;      ///< messages taken
  std::uint64_t bytes = 0;         ///< their payload bytes
  std::uint64_t chunks = 0;        ///< chunks written
  std::uint64_t fileBytes = 0;     ///< bytes written to the file
  std::uint64_t dropped = 0;       ///< messages refused (after a write error)
  std::uint64_t framesLost = 0;    ///< frames missing from sequence gaps (layer 0), per segment
  std::uint64_t frames = 0;        ///< layer-0 messages
  std::uint64_t segments = 0;
};

/// The MCAP writer: a MessageSink. Not thread-safe. After a write error (disk full, EFBIG, an
/// unwritable path) it refuses every message (write() false, counted as dropped) and error()
/// says why in one line; what was written before stays readable.
class McapWriter final : public wire::MessageSink {
 public:
  /// Creates (truncates) the file and writes magic + Header.
  static Result<std::unique_ptr<McapWriter>> open(const std::filesystem::path& path,
                                                  McapWriterOptions options = {});
  ~McapWriter() override;  ///< close()s
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// MessageSink: one message; publish time from payloadTimeNs.
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t logTimeNs) override;
  /// One message with both times given (recover, tools). `sequence`: the Message record's.
  bool writeMessage(std::string_view topic, std::span<const std::uint8_t> payload,
                    std::uint64_t logTimeNs, std::uint64_t publishTimeNs,
                    std::optional<std::uint32_t> sequence = std::nullopt);
  /// A Metadata record (closes the open chunk first: metadata lives between chunks).
  bool writeMetadata(std::string_view name, const std::map<std::string, std::string>& values);
  /// Closes the open chunk when it is older than chunkIntervalNs at `nowNs` (call while idle).
  void tick(std::uint64_t nowNs);
  /// Writes the open chunk now.
  bool flush();
  /// Open chunk, "lightstream.recorder" metadata, DataEnd, summary, footer. Idempotent.
  Status close();

  bool failed() const { return failed_; }
  const std::string& error() const { return error_; }
  const McapWriterCounters& counters() const { return counters_; }
  const std::filesystem::path& path() const { return path_; }
  /// Extra entries of the lightstream.recorder metadata written on close.
  void setRecorderInfo(std::string key, std::string value) { extra_[std::move(key)] = std::move(value); }

 private:
  struct ChannelState;
  McapWriter(int fd, std::filesystem::path path, McapWriterOptions options);
  bool put(const std::string& bytes);             // to the file (one write loop)
  bool closeChunk();
  std::uint16_t channelFor(std::string_view topic);
  void trackStream(std::string_view topic, std::span<const std::uint8_t> payload,
                   std::uint64_t logTimeNs);
  void fail(std::string why);

  int fd_ = -1;
  std::filesystem::path path_;
  McapWriterOptions options_;
  bool failed_ = false, closed_ = false;
  std::string error_;
  std::uint64_t offset_ = 0;          // bytes in the file
  std::uint32_t dataCrc_ = 0;         // CRC of the data section so far
  // Schemas by name -> id; channels by topic.
  std::map<std::string, std::uint16_t, std::less<>> schemaIds_;
  std::vector<std::string> schemaRecords_;   // summary copies
  std::map<std::string, std::uint16_t, std::less<>> channelIds_;
  std::vector<std::string> channelRecords_;  // summary copies, by id
  std::vector<std::uint64_t> channelCounts_;  // messages per channel id
  std::vector<std::uint32_t> channelSeq_;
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
  StreamTracker tracker_;
  std::map<std::string, std::uint64_t, std::less<>> topicBytes_;
  std::map<std::string, std::string> extra_;
  McapWriterCounters counters_;
};

/// The recorder of `serve --record`: writes to an McapWriter until it fails, then takes every
/// message without writing it (true), so a failing disk never looks like a loss of the served
/// stream; the writer's onError says once what happened.
class BestEffortRecorder final : public wire::MessageSink {
 public:
  explicit BestEffortRecorder(McapWriter& writer) : writer_(writer) {}
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t logTimeNs) override {
    if (!writer_.failed()) writer_.write(topic, payload, logTimeNs);
    return true;
  }

 private:
  McapWriter& writer_;
};

// ---- Reading ----

struct McapSchema {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};
struct McapChannel {
  std::uint16_t id = 0;
  std::uint16_t schemaId = 0;
  std::string topic, messageEncoding;
  std::map<std::string, std::string> metadata;
};
struct McapStatistics {
  std::uint64_t messageCount = 0;
  std::uint16_t schemaCount = 0;
  std::uint32_t channelCount = 0, attachmentCount = 0, metadataCount = 0, chunkCount = 0;
  std::uint64_t messageStartTime = 0, messageEndTime = 0;
  std::map<std::uint16_t, std::uint64_t> channelMessageCounts;
};
struct McapChunkIndex {
  std::uint64_t messageStartTime = 0, messageEndTime = 0;
  std::uint64_t chunkStartOffset = 0, chunkLength = 0;
  std::map<std::uint16_t, std::uint64_t> messageIndexOffsets;
  std::uint64_t messageIndexLength = 0;
  std::string compression;
  std::uint64_t compressedSize = 0, uncompressedSize = 0;
};
struct McapMetadata {
  std::string name;
  std::map<std::string, std::string> values;
};

/// One message as the reader hands it out (views valid during the callback only).
struct McapMessageView {
  const McapChannel* channel = nullptr;
  std::uint32_t sequence = 0;
  std::uint64_t logTimeNs = 0;
  std::uint64_t publishTimeNs = 0;
  std::span<const std::uint8_t> data;
};

/// A problem the reader found and stepped over (a CRC error names the chunk).
struct McapIssue {
  std::uint64_t offset = 0;
  std::string message;  ///< one line, e.g. "chunk 3 at byte 1234: CRC mismatch ..."
};

struct McapReadOptions {
  bool useSummary = true;  ///< false: always scan the data section (recover does)
  /// Called for every Metadata record met in file order (a scan; from the index otherwise).
  std::function<void(const McapMetadata&)> onMetadata;
};

/// What a read found.
struct McapReadResult {
  bool summaryUsed = false;     ///< chunks were found through the summary's chunk indexes
  bool complete = false;        ///< the file ends with DataEnd, summary and footer intact
  std::uint64_t chunks = 0;     ///< chunks whose messages were handed out
  std::uint64_t badChunks = 0;  ///< chunks skipped (CRC, decompression, malformed)
  std::uint64_t messages = 0;
  std::uint64_t validBytes = 0; ///< end of the last whole record of the data section
  std::vector<McapIssue> issues;
};

/// The MCAP reader. open() checks the magic and reads the summary when the footer is intact
/// (else the file is scanned when read). Memory is bounded by one chunk (kMaxChunkBytes) plus
/// the summary; truncated or corrupt input never crashes: what is whole is read, what is not is
/// reported in issues.
class McapReader {
 public:
  /// An error for a file that cannot be opened, is too short or does not start with the magic.
  static Result<std::unique_ptr<McapReader>> open(const std::filesystem::path& path);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  bool hasSummary() const { return hasSummary_; }
  const std::string& profile() const { return profile_; }
  const std::string& library() const { return library_; }
  /// From the summary (empty before a read when the file has none; a read fills channels).
  const std::map<std::uint16_t, McapSchema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, McapChannel>& channels() const { return channels_; }
  const std::optional<McapStatistics>& statistics() const { return statistics_; }
  const std::vector<McapChunkIndex>& chunkIndexes() const { return chunkIndexes_; }
  /// Metadata records: from the summary's index, or found by a read.
  const std::vector<McapMetadata>& metadata() const { return metadata_; }
  /// Problems met while opening (a bad summary CRC: the file is then scanned).
  const std::vector<McapIssue>& openIssues() const { return openIssues_; }
  std::uint64_t fileSize() const { return size_; }

  /// Every message in file order. `onMessage` returning false stops the read.
  McapReadResult read(const std::function<bool(const McapMessageView&)>& onMessage,
                      McapReadOptions options = {});

 private:
  McapReader() = default;
  bool readAt(std::uint64_t offset, void* out, std::size_t size);
  void readSummary();
  // `resync`: a candidate found by searching damaged bytes: it must carry a CRC that holds,
  // and a candidate that fails is not reported.
  bool chunkMessages(std::uint64_t offset, std::uint64_t index, McapReadResult& result,
                     const std::function<bool(const McapMessageView&)>& onMessage, bool& stop,
                     bool resync = false);
  // The next offset >= from that starts a plausible chunk record, or nullopt.
  std::optional<std::uint64_t> nextChunkCandidate(std::uint64_t from);
  void scanMetadataFromSummary(std::uint64_t offset, std::uint64_t length);

  int fd_ = -1;
  std::uint64_t size_ = 0;
  std::string profile_, library_;
  bool hasSummary_ = false;
  std::uint64_t dataEnd_ = 0;  // start of DataEnd (summary known)
  std::map<std::uint16_t, McapSchema> schemas_;
  std::map<std::uint16_t, McapChannel> channels_;
  std::optional<McapStatistics> statistics_;
  std::vector<McapChunkIndex> chunkIndexes_;
  std::vector<McapMetadata> metadata_;
  std::vector<McapIssue> openIssues_;
  std::string buffer_, uncompressed_;
};

/// Rebuilds a truncated, unclosed or damaged file: every message of every whole chunk (in file
/// order), the metadata found, then a new summary. The output is written with `options`.
struct RecoverReport {
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;
  std::uint64_t badChunks = 0;
  std::uint64_t lostBytes = 0;  ///< file bytes after the last whole record
  std::vector<McapIssue> issues;
};
Result<RecoverReport> recover(const std::filesystem::path& in, const std::filesystem::path& out,
                              McapWriterOptions options = {});

}  // namespace ls::record
