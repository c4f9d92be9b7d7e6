// ThreadedRecorder: see threaded_recorder.h. The ring holds records of
//   u32 topic bytes | u32 payload bytes | u64 log time | topic | payload | padding to 8,
// each contiguous: one that would cross the ring's end starts at offset 0 instead, the rest of
// the ring marked as skipped (a header whose topic size is kWrap, or nothing when fewer than
// 16 bytes are left).
#include "ls/record/threaded_recorder.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

#include "ls/wire/stream_writer.h"

namespace ls::record {
namespace {

constexpr std::size_t kHeaderBytes = 16;
constexpr std::uint32_t kWrap = 0xFFFFFFFFu;
constexpr std::size_t kMinQueueBytes = 4096;

constexpr std::uint64_t padded(std::uint64_t n) { return (n + 7u) & ~std::uint64_t{7}; }

}  // namespace

ThreadedRecorder::ThreadedRecorder(std::unique_ptr<McapWriter> writer,
                                   ThreadedRecorderOptions options)
    : writer_(std::move(writer)), options_(std::move(options)) {
  const std::size_t bytes = std::max(options_.queueBytes, kMinQueueBytes);
  ring_.resize(static_cast<std::size_t>(padded(bytes)));
  if (options_.tick && !options_.tickClock) options_.tickClock = wire::monotonicNowNs;
  thread_ = std::thread([this] { run(); });
}

ThreadedRecorder::~ThreadedRecorder() { (void)close(); }

bool ThreadedRecorder::write(std::string_view topic, std::span<const std::uint8_t> payload,
                             std::uint64_t logTimeNs) {
  const std::uint64_t size = ring_.size();
  const std::uint64_t need = padded(kHeaderBytes + topic.size() + payload.size());
  std::uint64_t droppedNow = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_ || stopping_) return true;  // after close: nothing is recorded (documented)
    const std::uint64_t offset = write_ % size;
    const std::uint64_t tail = size - offset;
    const std::uint64_t skip = tail < need ? tail : 0;  // start over at offset 0
    if (need > size || topic.size() >= kWrap || payload.size() >= kWrap ||
        write_ - read_ + skip + need > size) {
      ++counters_.dropped;
      if (!dropping_) {
        dropping_ = true;
        ++counters_.overflows;
        droppedNow = counters_.dropped;
      }
    } else {
      std::uint8_t* base = ring_.data();
      if (skip > 0) {
        if (tail >= kHeaderBytes) std::memcpy(base + offset, &kWrap, sizeof kWrap);
        write_ += skip;
      }
      std::uint8_t* p = base + write_ % size;
      const auto topicBytes = static_cast<std::uint32_t>(topic.size());
      const auto payloadBytes = static_cast<std::uint32_t>(payload.size());
      std::memcpy(p, &topicBytes, 4);
      std::memcpy(p + 4, &payloadBytes, 4);
      std::memcpy(p + 8, &logTimeNs, 8);
      if (!topic.empty()) std::memcpy(p + kHeaderBytes, topic.data(), topic.size());
      if (!payload.empty()) {
        std::memcpy(p + kHeaderBytes + topic.size(), payload.data(), payload.size());
      }
      write_ += need;
      ++counters_.queued;
      counters_.peakBytes = std::max(counters_.peakBytes, write_ - read_);
      dropping_ = false;
    }
  }
  // Outside the lock: the callback logs.
  if (droppedNow > 0 && options_.onOverflow) options_.onOverflow(droppedNow);
  return true;
}

void ThreadedRecorder::run() {
  // Below the serving thread (Linux: a thread's own nice value): on a busy machine the frame
  // loop gets the core first, and the recording catches up in the queue.
  if (options_.niceIncrement > 0) {
    const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
    errno = 0;
    const int current = ::getpriority(PRIO_PROCESS, tid);
    if (errno == 0) (void)::setpriority(PRIO_PROCESS, tid, current + options_.niceIncrement);
  }
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    // No notification per message (a futex wake on the frame path): the thread looks at the
    // queue every wakeInterval, and at once when close() asks it to stop.
    const auto deadline = std::chrono::steady_clock::now() + options_.wakeInterval;
    wake_.wait_until(lock, deadline, [this] { return stopping_ || syncTo_ > read_; });
    const std::uint64_t from = read_, to = write_;
    const bool stop = stopping_;
    lock.unlock();
    drain(from, to);
    if (options_.tick && !writer_->failed()) writer_->tick(options_.tickClock());
    lock.lock();
    read_ = to;
    drained_.notify_all();
    // Stopping: close() has been called, so no write() adds to the queue any more.
    if (stop && read_ == write_) break;
  }
}

void ThreadedRecorder::drain(std::uint64_t from, std::uint64_t to) {
  const std::uint64_t size = ring_.size();
  const std::uint8_t* base = ring_.data();
  std::uint64_t pos = from;
  while (pos < to) {
    const std::uint64_t offset = pos % size;
    const std::uint64_t tail = size - offset;
    if (tail < kHeaderBytes) {
      pos += tail;
      continue;
    }
    const std::uint8_t* p = base + offset;
    std::uint32_t topicBytes = 0, payloadBytes = 0;
    std::uint64_t logTimeNs = 0;
    std::memcpy(&topicBytes, p, 4);
    if (topicBytes == kWrap) {
      pos += tail;
      continue;
    }
    std::memcpy(&payloadBytes, p + 4, 4);
    std::memcpy(&logTimeNs, p + 8, 8);
    const std::string_view topic(reinterpret_cast<const char*>(p + kHeaderBytes), topicBytes);
    const std::span<const std::uint8_t> payload(p + kHeaderBytes + topicBytes, payloadBytes);
    if (!writer_->failed()) writer_->write(topic, payload, logTimeNs);
    pos += padded(kHeaderBytes + topicBytes + payloadBytes);
  }
}

void ThreadedRecorder::sync() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (stopping_ || read_ == write_) return;
  const std::uint64_t target = write_;
  syncTo_ = std::max(syncTo_, target);
  wake_.notify_one();
  drained_.wait(lock, [&] { return read_ >= target; });
}

Status ThreadedRecorder::close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return closeStatus_;
    stopping_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  const ThreadedRecorderCounters c = counters();
  writer_->setRecorderInfo("queue_dropped", std::to_string(c.dropped));
  writer_->setRecorderInfo("queue_overflows", std::to_string(c.overflows));
  writer_->setRecorderInfo("queue_peak_bytes", std::to_string(c.peakBytes));
  writer_->setRecorderInfo("queue_bytes", std::to_string(ring_.size()));
  closeStatus_ = writer_->close();
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  return closeStatus_;
}

ThreadedRecorderCounters ThreadedRecorder::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

}  // namespace ls::record
