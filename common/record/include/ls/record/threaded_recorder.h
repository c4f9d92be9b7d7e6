#pragma once
// ThreadedRecorder: the recorder of `serve --record` off the frame path. The serving thread only
// copies each message into a bounded ring of bytes (one allocation, made at construction); a
// writer thread of its own takes the queued messages in order and hands them to an McapWriter,
// which builds the chunks, compresses them (zstd) and writes them to the file. So the frame loop
// never waits for compression or the disk.
//
// When the disk cannot keep up: the ring holds options.queueBytes (default 64 MiB, close to 3
// minutes of the default stream's ~400 kB/s of uncompressed messages); a message that does not fit is dropped, never waited for
// (the served stream keeps its pace), and counted: counters().dropped, onOverflow once at the
// start of every run of drops (serve logs a warning), and the recording's lightstream.recorder
// metadata on close ("queue_dropped"; the tracker's frames_lost shows the frames they broke).
// What was queued is always written: close() (serve calls it on --frames, on the source's end
// and on SIGINT / SIGTERM) lets the thread drain the whole queue, then closes the file.
//
// Like BestEffortRecorder, write() returns true for every message (a failing or slow disk never
// looks like a loss of the served stream) and after a write error of the McapWriter (its
// onError says it once, from the writer thread) messages are taken and not written.
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string_view>
#include <thread>
#include <vector>

#include "ls/core/result.h"
#include "ls/record/mcap.h"
#include "ls/wire/sink.h"

namespace ls::record {

struct ThreadedRecorderOptions {
  /// Bytes of the queue (each message takes its topic and payload + 16 bytes, rounded up to a
  /// multiple of 8); at least 4 KiB.
  std::size_t queueBytes = 64u << 20;
  /// The writer thread takes what is queued at least this often (and at close).
  std::chrono::milliseconds wakeInterval{20};
  /// After every batch the writer thread calls McapWriter::tick(tickClock()) (a chunk older
  /// than the writer's chunkIntervalNs is closed while the stream is idle); tickClock must be
  /// the clock of the log times; unset: wire::monotonicNowNs, StreamWriter's. tick = false: never
  /// (a file then depends on the messages alone, not on when the thread woke: tests).
  std::function<std::uint64_t()> tickClock;
  bool tick = true;
  /// The writer thread's nice value is raised by this much (Linux: per thread), so that on a
  /// busy machine the frame loop is scheduled first; 0: as the process.
  int niceIncrement = 10;
  /// Called on the thread that calls write(), with the drops so far, at the first drop after a
  /// message that was queued (once per run of drops).
  std::function<void(std::uint64_t dropped)> onOverflow;
};

struct ThreadedRecorderCounters {
  std::uint64_t queued = 0;      ///< messages taken into the queue
  std::uint64_t dropped = 0;     ///< messages dropped: the queue was full (or the message larger)
  std::uint64_t overflows = 0;   ///< runs of drops
  std::uint64_t peakBytes = 0;   ///< most bytes the queue held
};

class ThreadedRecorder final : public wire::MessageSink {
 public:
  /// Starts the writer thread; the writer belongs to the recorder from now on.
  explicit ThreadedRecorder(std::unique_ptr<McapWriter> writer,
                            ThreadedRecorderOptions options = {});
  ~ThreadedRecorder() override;  ///< close()s
  ThreadedRecorder(const ThreadedRecorder&) = delete;
  ThreadedRecorder& operator=(const ThreadedRecorder&) = delete;

  /// Queues one message (a copy), or drops and counts it when the queue is full. Always true.
  bool write(std::string_view topic, std::span<const std::uint8_t> payload,
             std::uint64_t logTimeNs) override;
  /// Blocks until every message queued so far has been handed to the McapWriter (tests and
  /// tools; the frame loop never waits for the disk).
  void sync();
  /// Writes everything queued, stops the thread, records the queue's counters in the
  /// lightstream.recorder metadata and closes the file (McapWriter::close). Idempotent; no
  /// write() may run concurrently with it, and a write() after it records nothing.
  Status close();

  ThreadedRecorderCounters counters() const;
  /// The McapWriter: read its counters() / error() only after close().
  const McapWriter& writer() const { return *writer_; }

 private:
  void run();
  // Messages of [from, to) of the ring, to the writer (writer thread, outside the lock).
  void drain(std::uint64_t from, std::uint64_t to);

  std::unique_ptr<McapWriter> writer_;
  ThreadedRecorderOptions options_;
  std::vector<std::uint8_t> ring_;
  mutable std::mutex mutex_;
  std::condition_variable wake_, drained_;
  // Positions in the ring as running byte counts (offset = position % ring size): the writer
  // thread owns [read_, write_), the producer the rest.
  std::uint64_t read_ = 0, write_ = 0;
  bool stopping_ = false, closed_ = false, dropping_ = false;
  std::uint64_t syncTo_ = 0;  // sync(): take the queue now when read_ is below this
  Status closeStatus_;
  ThreadedRecorderCounters counters_;
  std::thread thread_;
};

}  // namespace ls::record
