// ThreadedRecorder: the messages go through its queue and writer thread into the same MCAP file
// as straight into an McapWriter, none is lost at close, a full queue drops and counts.
#include "ls/record/threaded_recorder.h"

#include <sys/stat.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "record_test_util.h"

namespace ls::record {
namespace {

using test::readAll;
using test::readFile;
using test::tempDir;

McapWriterOptions smallChunks() {
  McapWriterOptions o;
  o.chunkBytes = 64u << 10;  // several chunks per second of frames
  return o;
}

std::unique_ptr<McapWriter> openWriter(const std::filesystem::path& path,
                                       McapWriterOptions o = smallChunks()) {
  Result<std::unique_ptr<McapWriter>> w = McapWriter::open(path, std::move(o));
  EXPECT_TRUE(w.ok()) << (w.ok() ? "" : w.error());
  return w ? std::move(w.value()) : nullptr;
}

std::uint64_t fileSize(const std::filesystem::path& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : 0;
}

std::map<std::string, std::string> recorderMetadata(const std::filesystem::path& path) {
  Result<std::unique_ptr<McapReader>> r = McapReader::open(path);
  EXPECT_TRUE(r.ok());
  if (!r) return {};
  for (const McapMetadata& m : r.value()->metadata())
    if (m.name == "lightstream.recorder") return m.values;
  return {};
}

void expectSameMessages(const std::vector<wire::MemorySink::Message>& want,
                        const std::vector<wire::MemorySink::Message>& got) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t k = 0; k < want.size(); ++k) {
    ASSERT_EQ(got[k].topic, want[k].topic) << "message " << k;
    ASSERT_EQ(got[k].payload, want[k].payload) << "message " << k;
    ASSERT_EQ(got[k].logTimeNs, want[k].logTimeNs) << "message " << k;
  }
}

// The file up to the recorder's closing Metadata record (whose queue counters are the threaded
// path's own): every schema, channel, chunk and segment record.
std::string dataBeforeRecorderMetadata(const std::string& file) {
  const std::size_t at = file.find("lightstream.recorder");
  // opcode, u64 record length, u32 name length, name
  EXPECT_TRUE(at != std::string::npos && at >= 13);
  return at != std::string::npos && at >= 13 ? file.substr(0, at - 13) : std::string();
}

// Through the queue, drained by the thread while frames are still being written (1 ms wakes),
// the file holds the same bytes as one written straight by an McapWriter: same chunks, same
// compression, every message byte for byte.
TEST(ThreadedRecorder, WritesTheSameFileAsTheWriterItself) {
  const auto direct = tempDir() / "threaded_direct.mcap";
  const auto threaded = tempDir() / "threaded_queue.mcap";
  const test::Take want = test::makeTake(direct, smallChunks(), 300, 648);

  test::Take take;
  {
    ThreadedRecorderOptions q;
    q.wakeInterval = std::chrono::milliseconds(1);
    q.tick = false;  // chunks closed by the messages alone, as in the direct file
    ThreadedRecorder rec(openWriter(threaded), q);
    std::uint64_t clock = 1'000'000'000;
    test::writeFrames(rec, take, 300, 648, clock);
    ASSERT_TRUE(rec.close().ok());
    EXPECT_EQ(rec.counters().dropped, 0u);
    EXPECT_EQ(rec.counters().queued, take.sent.messages.size());
    EXPECT_GT(rec.writer().counters().chunks, 3u);
  }
  expectSameMessages(want.sent.messages, take.sent.messages);  // the same take
  const std::string a = readFile(direct), b = readFile(threaded);
  EXPECT_EQ(dataBeforeRecorderMetadata(a), dataBeforeRecorderMetadata(b));

  const test::ReadBack rb = readAll(threaded);
  EXPECT_TRUE(rb.result.complete);
  EXPECT_EQ(rb.result.badChunks, 0u);
  expectSameMessages(take.sent.messages, rb.messages);
  const auto meta = recorderMetadata(threaded);
  EXPECT_EQ(meta.at("queue_dropped"), "0");
  EXPECT_EQ(meta.at("messages"), std::to_string(take.sent.messages.size()));
}

// close() with the whole take still queued (the thread would not look for an hour): nothing
// was on disk but the header, and after close every message is in the file.
TEST(ThreadedRecorder, CloseWritesEverythingStillQueued) {
  const auto path = tempDir() / "threaded_close.mcap";
  ThreadedRecorderOptions q;
  q.wakeInterval = std::chrono::hours(1);
  ThreadedRecorder rec(openWriter(path), q);
  const std::uint64_t headerOnly = fileSize(path);
  test::Take take;
  std::uint64_t clock = 1'000'000'000;
  test::writeFrames(rec, take, 120, 648, clock);
  EXPECT_EQ(fileSize(path), headerOnly);  // all of it still in the queue
  EXPECT_EQ(rec.counters().queued, take.sent.messages.size());
  ASSERT_TRUE(rec.close().ok());
  EXPECT_TRUE(rec.close().ok());  // idempotent

  const test::ReadBack rb = readAll(path);
  EXPECT_TRUE(rb.result.complete);
  expectSameMessages(take.sent.messages, rb.messages);
  EXPECT_EQ(rec.writer().counters().messages, take.sent.messages.size());
  EXPECT_EQ(recorderMetadata(path).at("frames_lost"), "0");
}

// A queue smaller than the take with nothing drained: the messages that do not fit are dropped
// (write() never waits), counted, reported once per run of drops and in the file's metadata;
// those that were queued are all in the file, in order.
TEST(ThreadedRecorder, FullQueueDropsCountsAndReports) {
  const auto path = tempDir() / "threaded_full.mcap";
  ThreadedRecorderOptions q;
  q.wakeInterval = std::chrono::hours(1);
  q.queueBytes = 256u << 10;
  std::uint64_t reported = 0, lastReport = 0;
  q.onOverflow = [&](std::uint64_t dropped) {
    ++reported;
    lastReport = dropped;
  };
  ThreadedRecorder rec(openWriter(path), q);
  test::Take take;
  std::uint64_t clock = 1'000'000'000;
  test::writeFrames(rec, take, 300, 648, clock);
  const ThreadedRecorderCounters c = rec.counters();
  EXPECT_GT(c.dropped, 0u);
  EXPECT_EQ(c.queued + c.dropped, take.sent.messages.size());
  EXPECT_LE(c.peakBytes, q.queueBytes);
  EXPECT_GE(reported, 1u);
  EXPECT_EQ(reported, c.overflows);
  EXPECT_LE(lastReport, c.dropped);
  ASSERT_TRUE(rec.close().ok());

  const test::ReadBack rb = readAll(path);
  ASSERT_EQ(rb.messages.size(), c.queued);
  // In order: a subsequence of what was sent.
  std::size_t k = 0;
  for (const wire::MemorySink::Message& m : rb.messages) {
    while (k < take.sent.messages.size() && !(take.sent.messages[k].topic == m.topic &&
                                              take.sent.messages[k].payload == m.payload))
      ++k;
    ASSERT_LT(k, take.sent.messages.size()) << "a message not sent, or out of order";
    ++k;
  }
  const auto meta = recorderMetadata(path);
  EXPECT_EQ(meta.at("queue_dropped"), std::to_string(c.dropped));
  EXPECT_EQ(meta.at("queue_overflows"), std::to_string(c.overflows));
}

// Messages of every size through a queue a few messages long, synced at random: records wrap
// around the ring's end at every offset (a skip marker, or a tail shorter than a header) and
// come out whole.
TEST(ThreadedRecorder, RingWrapsKeepEveryMessageWhole) {
  const auto path = tempDir() / "threaded_wrap.mcap";
  ThreadedRecorderOptions q;
  q.wakeInterval = std::chrono::hours(1);
  q.queueBytes = 8192;
  q.tick = false;
  ThreadedRecorder rec(openWriter(path), q);
  std::mt19937 rng(7);
  std::vector<wire::MemorySink::Message> sent;
  std::uint64_t queuedBytes = 0;
  constexpr std::size_t kMaxPayload = 1200;
  constexpr std::uint64_t kMaxNeed = (16 + 8 + kMaxPayload + 7) / 8 * 8;
  for (int i = 0; i < 3000; ++i) {
    const std::size_t n = std::uniform_int_distribution<std::size_t>(0, kMaxPayload)(rng);
    std::string payload(n, '\0');
    for (char& ch : payload) ch = static_cast<char>(rng());
    const std::string topic = "other/t" + std::to_string(i % 7);
    const std::uint64_t need = (16 + topic.size() + n + 7) / 8 * 8;
    // Room for this one and the end of the ring skipped once since the last sync (less than
    // one message): else sync first, so that nothing is dropped.
    if (queuedBytes + 2 * kMaxNeed > q.queueBytes) {
      rec.sync();
      queuedBytes = 0;
    }
    rec.write(topic, wire::bytesOf(payload), 1000 + static_cast<std::uint64_t>(i));
    queuedBytes += need;
    sent.push_back({topic, payload, 1000 + static_cast<std::uint64_t>(i)});
  }
  EXPECT_EQ(rec.counters().dropped, 0u);
  ASSERT_TRUE(rec.close().ok());
  const test::ReadBack rb = readAll(path);
  expectSameMessages(sent, rb.messages);
}

}  // namespace
}  // namespace ls::record
