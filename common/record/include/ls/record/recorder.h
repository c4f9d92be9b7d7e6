#pragma once
// Recorder: the loop of `lightstream-server record`: takes the messages of a stream (from any
// transport: the caller hands in receive(), e.g. a ZeroMQ Subscriber's) and writes them to a
// take (McapWriter), optionally split into parts of a size, each beginning with the stream's
// StreamInfo. Empty results are errors (ErrorCode::kEmpty): no message at all (no server, a
// wrong stream id): the empty file is removed; messages but no frame (StreamInfo / heartbeats
// only): the file is kept.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "ls/core/result.h"

namespace ls::record {

struct RecorderOptions {
  std::filesystem::path out;
  std::string stream = "default";
  int layers = -1;           ///< >= 0: layers 0..K only (-1: every topic of the stream)
  int level = -1;            ///< >= 0: light level K only
  double durationS = 0.0;    ///< 0: until stop
  bool zstd = true;
  double splitMb = 0.0;      ///< 0: one file; else parts OUT-000.mcap, OUT-001.mcap, ...
  std::string source;        ///< where the messages come from (the recorder record's "source")
  std::string library = "lightstream";  ///< the MCAP Header's library
  /// 0.9 s: with a 50 ms receive poll and the write, a kill -9 loses at most about 1 s.
  std::uint64_t chunkIntervalNs = 900'000'000;
};

/// One message as the transport hands it over.
struct IncomingMessage {
  std::string topic;
  std::vector<std::uint8_t> payload;
};

struct RecorderHooks {
  /// Waits up to `timeout` for a message into `out`; false when none came.
  std::function<bool(std::chrono::milliseconds timeout, IncomingMessage& out)> receive;
  /// The file is open / a new part began (systemd READY / STATUS), called every loop (WATCHDOG),
  /// the loop ended (STOPPING). Each may be unset.
  std::function<void(const std::filesystem::path&)> onOpen;
  std::function<void()> onLoop;
  std::function<void()> onStopping;
};

struct RecordedPart {
  std::filesystem::path path;
  std::uint64_t messages = 0, frames = 0, framesLost = 0, segments = 0, chunks = 0, fileBytes = 0;
};

struct RecordReport {
  std::vector<RecordedPart> parts;
  std::uint64_t messages = 0, frames = 0, framesLost = 0, segments = 0;
};

class Recorder {
 public:
  /// Checks the options (stream id, split size): kInvalidArgument.
  static Result<Recorder> make(RecorderOptions options);
  /// The topics to subscribe to (a prefix of the whole stream, or the chosen ones).
  std::vector<std::string> topics() const;
  /// "part 000" name of `--split-mb` (take.mcap -> take-000.mcap).
  static std::filesystem::path partPath(const std::filesystem::path& out, int part);
  /// Records until options.durationS, `stop` or a write error (logged, with the lines of
  /// `record`); the counts of every part.
  Result<RecordReport> run(const RecorderHooks& hooks, const std::atomic<bool>& stop);

 private:
  explicit Recorder(RecorderOptions options) : options_(std::move(options)) {}
  RecorderOptions options_;
};

}  // namespace ls::record
