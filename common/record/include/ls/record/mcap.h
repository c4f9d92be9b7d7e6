#pragma once
// The lightstream layer of ls_record: a take is an MCAP file (the generic layer,
// ls/record/mcap_file.h) of the wire stream itself: one channel per wire topic (message encoding
// "protobuf"), whose schema is the lightstream.v1 message of the topic's kind (LightFrame,
// StreamInfo, Heartbeat, Stats, EnvironmentImage) with the schema's FileDescriptorSet built at
// run time from the compiled-in descriptor (imports first), so it always matches the code.
// log_time is when the recorder took the message (its monotonic clock, the sink's logTimeNs);
// publish_time is the frame's capture time for a layer, the payload's publish time for a
// heartbeat or Stats, else the log time.
//
// Chunks are closed at a size limit and at least every chunkIntervalNs of log time (and by
// tick() while idle), so a killed recorder loses at most the open chunk: the file is then
// readable by a scan and by recover(). Metadata records: "lightstream.segment" when a stream
// (re)starts (first StreamInfo, a changed StreamInfo, a sequence going back) and
// "lightstream.recorder" on close (counts, frames lost to sequence gaps, messages the sink could
// not write). The names of the generic layer are kept here as the take's (McapReader, ...).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>

#include "ls/core/result.h"
#include "ls/record/mcap_file.h"
#include "ls/wire/sink.h"

namespace ls::record {

using mcap::crc32Update;
using mcap::kMaxChannels;
using mcap::kMaxChunkBytes;
using mcap::kMaxRecordBytes;
using mcap::kMaxSchemas;
using mcap::Op;
inline constexpr const std::uint8_t (&kMcapMagic)[8] = mcap::kMagic;
using McapSchema = mcap::Schema;
using McapChannel = mcap::Channel;
using McapStatistics = mcap::Statistics;
using McapChunkIndex = mcap::ChunkIndex;
using McapMetadata = mcap::Metadata;
using McapMessageView = mcap::MessageView;
using McapIssue = mcap::Issue;
using McapReadOptions = mcap::ReadOptions;
using McapReadResult = mcap::ReadResult;
using McapReader = mcap::Reader;
using RecoverReport = mcap::RecoverReport;

/// The lightstream.v1 FileDescriptorSet (serialised), as stored in every Schema record.
const std::string& lightstreamDescriptorSet();
/// "lightstream.v1.LightFrame" / StreamInfo / Heartbeat / Stats for a topic ("" for another).
std::string schemaNameForTopic(std::string_view topic);
/// The publish time of a payload as the writer stores it (see above); nullopt when the payload
/// has none that can be read (then the log time is used).
std::optional<std::uint64_t> payloadTimeNs(std::string_view topic,
                                           std::span<const std::uint8_t> payload);

/// Follows the streams in a sequence of messages as the recorder and `inspect` see them: a new
/// segment at a stream's first StreamInfo, a changed StreamInfo, or a frame sequence going back
/// on a topic that already had a later one; frames = distinct frame sequences (the first layer-0
/// or level message of each), frames lost = the gaps between them within a segment.
///
/// A publisher's last-value re-send to a late joiner (net/publisher.h) can arrive in the middle
/// of a frame: after layer 0 of frame n, the other layers and levels of frame n - 1 (their last
/// values). Such a message, older than the stream's newest frame on a topic not seen yet in the
/// segment, is stale: neither a frame nor a sequence going back (it was both before: a take
/// showed "sequence went back from 483 to 482" and one frame more than inspect counted). A
/// repeated sequence (a re-send of the newest value) is neither either.
class StreamTracker {
 public:
  /// One message; the reason when it starts a segment ("first StreamInfo", ...).
  std::optional<std::string> feed(std::string_view topic, std::span<const std::uint8_t> payload);
  std::uint64_t frames() const { return frames_; }        ///< distinct frame sequences
  std::uint64_t framesLost() const { return lost_; }
  std::uint64_t gaps() const { return gaps_; }            ///< places where frames were lost
  std::uint64_t segments() const { return segments_; }
  std::uint64_t stale() const { return stale_; }          ///< stale re-sends stepped over

 private:
  struct Stream {
    std::optional<std::uint64_t> newest;             // newest frame sequence of the segment
    std::map<std::string, std::uint64_t, std::less<>> topics;  // last sequence per topic
  };
  std::map<std::string, std::string, std::less<>> lastInfo_;
  std::map<std::string, Stream, std::less<>> streams_;
  std::uint64_t frames_ = 0, lost_ = 0, gaps_ = 0, segments_ = 0, stale_ = 0;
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
  std::uint64_t framesLost = 0;    ///< frames missing from sequence gaps, per segment
  std::uint64_t frames = 0;        ///< distinct frames (StreamTracker)
  std::uint64_t segments = 0;
};

/// The take writer: a MessageSink on an mcap::Writer. Not thread-safe. After a write error
/// (disk full, EFBIG, an unwritable path) it refuses every message (write() false, counted as
/// dropped) and error() says why in one line; what was written before stays readable.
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
  /// One message with both times given (tools). `sequence`: the Message record's.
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

  bool failed() const;
  const std::string& error() const { return *sharedError_; }
  McapWriterCounters counters() const;
  const std::filesystem::path& path() const;
  /// Extra entries of the lightstream.recorder metadata written on close.
  void setRecorderInfo(std::string key, std::string value) { extra_[std::move(key)] = std::move(value); }

 private:
  McapWriter(std::unique_ptr<mcap::Writer> file, McapWriterOptions options,
             std::shared_ptr<std::string> error);
  std::optional<std::uint16_t> channelFor(std::string_view topic);
  void trackStream(std::string_view topic, std::span<const std::uint8_t> payload,
                   std::uint64_t logTimeNs);

  std::unique_ptr<mcap::Writer> file_;
  McapWriterOptions options_;
  std::shared_ptr<std::string> sharedError_;  // set by the file's onError, with the suffix
  std::uint64_t refused_ = 0;  // messages beyond kMaxChannels
  StreamTracker tracker_;
  std::map<std::string, std::uint64_t, std::less<>> topicBytes_;
  std::map<std::string, std::string> extra_;
};

/// The lightstream.recorder metadata of a take: counts, compression, bytes per topic.
std::map<std::string, std::string> recorderMetadata(
    const McapWriterCounters& counters, bool zstd,
    const std::map<std::string, std::uint64_t, std::less<>>& topicBytes);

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

/// Rebuilds a truncated, unclosed or damaged take (mcap::recover): every message of every whole
/// chunk (in file order), the segments found, then a new lightstream.recorder record (counts of
/// what was recovered, "recovered_from", "recovered_lost_bytes") and a new summary.
Result<RecoverReport> recover(const std::filesystem::path& in, const std::filesystem::path& out,
                              McapWriterOptions options = {});

}  // namespace ls::record
