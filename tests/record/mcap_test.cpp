// McapWriter / McapReader / recover (common/record): round trips, truncation, corruption,
// disk full, segments and losses.
#include "ls/record/mcap.h"

#include <csignal>
#include <random>
#include <set>
#include <cstdlib>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "ls/wire/frame.h"
#include "ls/wire/topic.h"
#include "record/record_test_util.h"

namespace ls::record {
namespace {

namespace fs = std::filesystem;
using test::makeTake;
using test::readAll;

void expectSame(const std::vector<wire::MemorySink::Message>& got,
                const std::vector<wire::MemorySink::Message>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].topic, want[i].topic) << i;
    ASSERT_EQ(got[i].payload, want[i].payload) << i;
    ASSERT_EQ(got[i].logTimeNs, want[i].logTimeNs) << i;
  }
}

// `got` is a prefix of `want`, message by message, byte for byte.
void expectPrefix(const std::vector<wire::MemorySink::Message>& got,
                  const std::vector<wire::MemorySink::Message>& want) {
  ASSERT_LE(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].topic, want[i].topic) << i;
    ASSERT_EQ(got[i].payload, want[i].payload) << i;
  }
}

class RoundTrip : public ::testing::TestWithParam<bool> {};

TEST_P(RoundTrip, EveryMessageByteIdenticalThroughSummaryAndScan) {
  McapWriterOptions o;
  o.zstd = GetParam();
  o.chunkBytes = 16 << 10;
  const fs::path p = test::tempDir() / (GetParam() ? "rt-zstd.mcap" : "rt-none.mcap");
  const test::Take take = makeTake(p, o, 120, 256);
  ASSERT_GT(take.sent.messages.size(), 600u);

  Result<std::unique_ptr<McapReader>> r = McapReader::open(p);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_TRUE(r.value()->hasSummary());
  ASSERT_TRUE(r.value()->statistics().has_value());
  EXPECT_EQ(r.value()->statistics()->messageCount, take.sent.messages.size());
  EXPECT_GT(r.value()->chunkIndexes().size(), 3u);
  for (const McapChunkIndex& ci : r.value()->chunkIndexes()) {
    EXPECT_EQ(ci.compression, GetParam() ? "zstd" : "");
  }
  // Schemas: the four message types, each the whole FileDescriptorSet.
  std::set<std::string> names;
  for (const auto& [id, s] : r.value()->schemas()) {
    EXPECT_EQ(s.encoding, "protobuf");
    EXPECT_EQ(s.data, lightstreamDescriptorSet());
    names.insert(s.name);
  }
  EXPECT_EQ(names, (std::set<std::string>{"lightstream.v1.LightFrame", "lightstream.v1.StreamInfo",
                                          "lightstream.v1.Heartbeat", "lightstream.v1.Stats"}));
  for (const auto& [id, c] : r.value()->channels()) EXPECT_EQ(c.messageEncoding, "protobuf");

  test::ReadBack viaSummary = readAll(p);
  EXPECT_TRUE(viaSummary.result.summaryUsed);
  EXPECT_TRUE(viaSummary.result.issues.empty());
  expectSame(viaSummary.messages, take.sent.messages);
  McapReadOptions scan;
  scan.useSummary = false;
  test::ReadBack viaScan = readAll(p, scan);
  EXPECT_FALSE(viaScan.result.summaryUsed);
  expectSame(viaScan.messages, take.sent.messages);

  // Publish time: a layer's capture time (the fake clock - 5 ms), a heartbeat's publish time.
  for (std::size_t i = 0; i < viaSummary.messages.size(); ++i) {
    const auto& m = viaSummary.messages[i];
    const wire::TopicParts parts = wire::parseTopic(m.topic);
    if (parts.kind == wire::TopicKind::kLayer) {
      Result<wire::DecodedLayer> d = wire::decodeLayer(m.payload);
      ASSERT_TRUE(d.ok());
      EXPECT_EQ(viaSummary.publishTimes[i], d->meta.captureTimeNs);
    } else if (parts.kind == wire::TopicKind::kInfo) {
      EXPECT_EQ(viaSummary.publishTimes[i], m.logTimeNs);
    }
  }
  // Metadata: one segment and the recorder's counts.
  int segments = 0, recorder = 0;
  for (const McapMetadata& md : r.value()->metadata()) {
    if (md.name == "lightstream.segment") ++segments;
    if (md.name == "lightstream.recorder") {
      ++recorder;
      EXPECT_EQ(md.values.at("frames"), "120");
      EXPECT_EQ(md.values.at("frames_lost"), "0");
    }
  }
  EXPECT_EQ(segments, 1);
  EXPECT_EQ(recorder, 1);
}

INSTANTIATE_TEST_SUITE_P(Compression, RoundTrip, ::testing::Values(false, true),
                         [](const auto& p) { return p.param ? "zstd" : "none"; });

TEST(McapReader, NotMcapIsOneLineError) {
  const fs::path p = test::tempDir() / "not.mcap";
  test::writeFile(p, "{\"frames\": []}\n");
  Result<std::unique_ptr<McapReader>> r = McapReader::open(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("not an MCAP file"), std::string::npos);
  EXPECT_EQ(r.error().find('\n'), std::string::npos);
  test::writeFile(p, "");
  EXPECT_FALSE(McapReader::open(p).ok());
  EXPECT_FALSE(McapReader::open(test::tempDir() / "missing.mcap").ok());
}

// Every prefix of a multi-chunk file: no crash, only whole messages of the original, in order,
// never fewer for a longer prefix; recover of a prefix reads the same messages again.
TEST(McapReader, TruncationAtManyPointsNeverCrashesNorShrinks) {
  McapWriterOptions o;
  o.chunkBytes = 4 << 10;
  const fs::path p = test::tempDir() / "trunc.mcap";
  const test::Take take = makeTake(p, o, 90, 72);
  const std::string bytes = test::readFile(p);
  const char* env = std::getenv("LS_TRUNCATE_POINTS");
  const std::size_t points = env ? static_cast<std::size_t>(std::atol(env)) : 10000;
  const fs::path cut = test::tempDir() / "cut.mcap";
  const fs::path fixed = test::tempDir() / "cut-fixed.mcap";
  std::size_t last = 0, recovered = 0;
  for (std::size_t k = 0; k <= points; ++k) {
    const std::size_t len = bytes.size() * k / points;
    test::writeFile(cut, std::string_view(bytes).substr(0, len));
    Result<std::unique_ptr<McapReader>> r = McapReader::open(cut);
    if (len < 8) {
      EXPECT_FALSE(r.ok());
      continue;
    }
    ASSERT_TRUE(r.ok()) << len << ": " << r.error();
    test::ReadBack rb = readAll(cut);
    expectPrefix(rb.messages, take.sent.messages);
    ASSERT_GE(rb.messages.size(), last) << "prefix " << len;
    last = rb.messages.size();
    if (k % (points / 50 + 1) == 0) {
      Result<RecoverReport> rep = recover(cut, fixed);
      ASSERT_TRUE(rep.ok()) << rep.error();
      test::ReadBack again = readAll(fixed);
      EXPECT_TRUE(again.result.summaryUsed);
      expectSame(again.messages, rb.messages);
      ++recovered;
    }
  }
  EXPECT_EQ(last, take.sent.messages.size());
  EXPECT_GT(recovered, 10u);
}

TEST(McapReader, FlippedByteIsACrcErrorNamingTheChunk) {
  McapWriterOptions o;
  o.zstd = false;
  o.chunkBytes = 4 << 10;
  const fs::path p = test::tempDir() / "flip.mcap";
  const test::Take take = makeTake(p, o, 60, 72);
  std::uint64_t at = 0, chunkMessages = 0;
  {
    Result<std::unique_ptr<McapReader>> r = McapReader::open(p);
    ASSERT_TRUE(r.ok());
    ASSERT_GT(r.value()->chunkIndexes().size(), 3u);
    const McapChunkIndex& ci = r.value()->chunkIndexes()[2];
    at = ci.chunkStartOffset + ci.chunkLength - 10;  // inside the last message's payload
  }
  for (const bool scan : {false, true}) {
    std::string bytes = test::readFile(p);
    bytes[at] = static_cast<char>(bytes[at] ^ 0x5A);
    const fs::path bad = test::tempDir() / "flipped.mcap";
    test::writeFile(bad, bytes);
    McapReadOptions ro;
    ro.useSummary = !scan;
    test::ReadBack rb = readAll(bad, ro);
    ASSERT_EQ(rb.result.badChunks, 1u);
    ASSERT_FALSE(rb.result.issues.empty());
    EXPECT_NE(rb.result.issues[0].message.find("chunk 2 at byte"), std::string::npos)
        << rb.result.issues[0].message;
    EXPECT_NE(rb.result.issues[0].message.find("CRC mismatch"), std::string::npos);
    // Whatever is handed out is an original message (no fabricated frame).
    std::set<std::string> originals;
    for (const auto& m : take.sent.messages) originals.insert(m.topic + '\0' + m.payload);
    for (const auto& m : rb.messages) EXPECT_TRUE(originals.contains(m.topic + '\0' + m.payload));
    chunkMessages = take.sent.messages.size() - rb.messages.size();
    EXPECT_GT(chunkMessages, 0u);
  }
}

// Random damage anywhere in the file (summary, indexes, chunk headers, payloads): the reader
// never crashes and hands out only messages that were written.
TEST(McapReader, RandomFlipsNeverFabricateMessages) {
  McapWriterOptions o;
  o.chunkBytes = 4 << 10;
  const fs::path p = test::tempDir() / "rand.mcap";
  const test::Take take = makeTake(p, o, 60, 72);
  const std::string bytes = test::readFile(p);
  std::set<std::string> originals;
  for (const auto& m : take.sent.messages) originals.insert(m.topic + '\0' + m.payload);
  std::mt19937 rng(7);
  const fs::path bad = test::tempDir() / "rand-bad.mcap";
  for (int k = 0; k < 400; ++k) {
    std::string b = bytes;
    const int flips = 1 + k % 4;
    for (int f = 0; f < flips; ++f) {
      const std::size_t at = std::uniform_int_distribution<std::size_t>(8, b.size() - 1)(rng);
      b[at] = static_cast<char>(b[at] ^ (1 + rng() % 255));
    }
    test::writeFile(bad, b);
    for (const bool summary : {true, false}) {
      McapReadOptions ro;
      ro.useSummary = summary;
      test::ReadBack rb = readAll(bad, ro);
      for (const auto& m : rb.messages) {
        ASSERT_TRUE(originals.contains(m.topic + '\0' + m.payload)) << "iteration " << k;
      }
    }
  }
}

// A damaged record length in the middle of an unclosed file: the scan (and recover) search
// for the next whole chunk and read everything after the damage.
TEST(McapReader, ScanResynchronisesAfterADamagedLength) {
  McapWriterOptions o;
  o.zstd = false;
  o.chunkBytes = 4 << 10;
  const fs::path p = test::tempDir() / "resync.mcap";
  const test::Take take = makeTake(p, o, 60, 72);
  McapChunkIndex ci;
  {
    Result<std::unique_ptr<McapReader>> r = McapReader::open(p);
    ASSERT_TRUE(r.ok());
    ASSERT_GT(r.value()->chunkIndexes().size(), 5u);
    ci = r.value()->chunkIndexes()[2];
  }
  std::string bytes = test::readFile(p);
  bytes[ci.chunkStartOffset + 8] = static_cast<char>(0x7F);  // the length's top byte: huge
  const fs::path bad = test::tempDir() / "resync-bad.mcap";
  test::writeFile(bad, bytes.substr(0, bytes.size() - 100));  // and no summary
  test::ReadBack rb = readAll(bad);
  EXPECT_FALSE(rb.result.summaryUsed);
  ASSERT_FALSE(rb.result.issues.empty());
  EXPECT_NE(rb.result.issues[0].message.find("searching the rest"), std::string::npos);
  // Every message but chunk 2's, in order.
  const test::ReadBack whole = readAll(p);
  std::size_t inChunk2 = 0;
  for (std::size_t i = 0; i < whole.messages.size(); ++i) {
    if (whole.messages[i].logTimeNs >= ci.messageStartTime &&
        whole.messages[i].logTimeNs <= ci.messageEndTime) {
      ++inChunk2;
    }
  }
  EXPECT_GT(inChunk2, 0u);
  EXPECT_GE(rb.messages.size() + inChunk2 + 20, take.sent.messages.size());
  EXPECT_LT(rb.messages.size(), take.sent.messages.size());
  std::set<std::string> originals;
  for (const auto& m : take.sent.messages) originals.insert(m.topic + '\0' + m.payload);
  for (const auto& m : rb.messages) EXPECT_TRUE(originals.contains(m.topic + '\0' + m.payload));
  const fs::path fixed = test::tempDir() / "resync-fixed.mcap";
  Result<RecoverReport> rep = recover(bad, fixed);
  ASSERT_TRUE(rep.ok()) << rep.error();
  EXPECT_EQ(readAll(fixed).messages.size(), rb.messages.size());
}

// A recorder killed before close: the file has no summary; a scan reads every written chunk.
TEST(McapReader, UnclosedFileIsScanned) {
  const fs::path p = test::tempDir() / "open.mcap";
  McapWriterOptions o;
  o.chunkBytes = 8 << 10;
  Result<std::unique_ptr<McapWriter>> w = McapWriter::open(p, o);
  ASSERT_TRUE(w.ok());
  test::Take take;
  std::uint64_t clock = 1'000'000'000;
  test::writeFrames(*w.value(), take, 60, 72, clock);
  ASSERT_TRUE(w.value()->flush());
  test::ReadBack rb = readAll(p);
  EXPECT_FALSE(rb.result.summaryUsed);
  EXPECT_FALSE(rb.result.complete);
  expectSame(rb.messages, take.sent.messages);
}

TEST(McapWriter, ChunkClosedAtLeastEverySecondOfLogTime) {
  const fs::path p = test::tempDir() / "age.mcap";
  McapWriterOptions o;
  o.chunkBytes = 64 << 20;
  Result<std::unique_ptr<McapWriter>> w = McapWriter::open(p, o);
  ASSERT_TRUE(w.ok());
  test::Take take;
  std::uint64_t clock = 1'000'000'000;
  test::writeFrames(*w.value(), take, 300, 72, clock);  // 10 s at 30 Hz
  ASSERT_TRUE(w.value()->close().ok());
  Result<std::unique_ptr<McapReader>> r = McapReader::open(p);
  ASSERT_TRUE(r.ok());
  ASSERT_GE(r.value()->chunkIndexes().size(), 10u);
  for (const McapChunkIndex& ci : r.value()->chunkIndexes()) {
    EXPECT_LT(ci.messageEndTime - ci.messageStartTime, 1'000'000'000u);
  }
  // tick() closes an idle chunk.
  const fs::path q = test::tempDir() / "tick.mcap";
  Result<std::unique_ptr<McapWriter>> w2 = McapWriter::open(q, o);
  ASSERT_TRUE(w2.ok());
  ASSERT_TRUE(w2.value()->write("ls1/x/hb/", wire::bytesOf("x"), 5'000'000'000));
  w2.value()->tick(5'500'000'000);
  EXPECT_EQ(w2.value()->counters().chunks, 0u);
  w2.value()->tick(6'000'000'000);
  EXPECT_EQ(w2.value()->counters().chunks, 1u);
}

TEST(McapWriter, SegmentsAndSequenceGapsInMetadata) {
  const fs::path p = test::tempDir() / "seg.mcap";
  Result<std::unique_ptr<McapWriter>> w = McapWriter::open(p, {});
  ASSERT_TRUE(w.ok());
  McapWriter& writer = *w.value();
  // Drops the layers of frame 5 on their way to the recorder: one frame lost.
  struct Dropper final : wire::MessageSink {
    McapWriter& to;
    explicit Dropper(McapWriter& t) : to(t) {}
    bool write(std::string_view topic, std::span<const std::uint8_t> payload,
               std::uint64_t t) override {
      if (wire::parseTopic(topic).kind == wire::TopicKind::kLayer) {
        Result<wire::DecodedLayer> d = wire::decodeLayer(payload);
        if (d && d->meta.sequence == 5) return true;
      }
      return to.write(topic, payload, t);
    }
  } dropper(writer);
  test::Take take;
  std::uint64_t clock = 1'000'000'000;
  test::writeFrames(dropper, take, 20, 72, clock);
  test::writeFrames(dropper, take, 20, 216, clock);  // a restarted server, another N
  ASSERT_TRUE(writer.close().ok());
  EXPECT_EQ(writer.counters().framesLost, 2u);
  EXPECT_EQ(writer.counters().segments, 2u);
  Result<std::unique_ptr<McapReader>> r = McapReader::open(p);
  ASSERT_TRUE(r.ok());
  std::vector<std::string> lights;
  for (const McapMetadata& md : r.value()->metadata()) {
    if (md.name == "lightstream.segment") lights.push_back(md.values.at("light_count"));
    if (md.name == "lightstream.recorder") {
      EXPECT_EQ(md.values.at("frames_lost"), "2");
    }
  }
  EXPECT_EQ(lights, (std::vector<std::string>{"72", "216"}));
}

// Disk full: a child process with RLIMIT_FSIZE (SIGXFSZ ignored, so write() fails with EFBIG)
// records until the writer fails; its error is one clear line and the chunks written before
// stay readable.
TEST(McapWriter, DiskFullIsAClearErrorAndEarlierChunksStayReadable) {
  const fs::path p = test::tempDir() / "full.mcap";
  int pipefd[2];
  ASSERT_EQ(::pipe(pipefd), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(pipefd[0]);
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit lim{200 << 10, 200 << 10};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    McapWriterOptions o;
    o.zstd = false;
    o.chunkBytes = 16 << 10;
    Result<std::unique_ptr<McapWriter>> w = McapWriter::open(p, o);
    if (!w) ::_exit(3);
    test::Take take;
    std::uint64_t clock = 1'000'000'000;
    for (int i = 0; i < 100 && !w.value()->failed(); ++i) test::writeFrames(*w.value(), take, 10, 256, clock);
    Status st = w.value()->close();
    const std::string msg = st.ok() ? "no error" : st.error();
    (void)!::write(pipefd[1], msg.data(), msg.size());
    ::_exit(st.ok() ? 4 : 0);
  }
  ::close(pipefd[1]);
  std::string msg;
  char buf[512];
  ssize_t n;
  while ((n = ::read(pipefd[0], buf, sizeof buf)) > 0) msg.append(buf, static_cast<std::size_t>(n));
  ::close(pipefd[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << msg;
  EXPECT_NE(msg.find("write failed (File too large)"), std::string::npos) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos);
  EXPECT_LE(fs::file_size(p), 200u << 10);
  test::ReadBack rb = readAll(p);
  EXPECT_GT(rb.result.chunks, 5u);
  EXPECT_GT(rb.messages.size(), 100u);
  const fs::path fixed = test::tempDir() / "full-fixed.mcap";
  Result<RecoverReport> rep = recover(p, fixed);
  ASSERT_TRUE(rep.ok()) << rep.error();
  EXPECT_EQ(readAll(fixed).messages.size(), rb.messages.size());
}

TEST(McapWriter, UnwritablePathIsOneLineError) {
  Result<std::unique_ptr<McapWriter>> w = McapWriter::open("/nonexistent-dir/x.mcap", {});
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().find("cannot create"), std::string::npos);
}

}  // namespace
}  // namespace ls::record

namespace ls::record {
namespace {

// The environment image (schema 1.5) is recorded like the rest: its own channel with the
// EnvironmentImage schema, byte for byte, its capture time as the publish time.
TEST(McapWriter, RecordsTheEnvironmentImage) {
  const fs::path p = test::tempDir() / "backdrop.mcap";
  Result<std::unique_ptr<McapWriter>> w = McapWriter::open(p, {});
  ASSERT_TRUE(w.ok()) << w.error();
  wire::MemorySink sent;
  wire::TeeSink tee;
  tee.add(sent);
  tee.add(*w.value());
  wire::StreamWriterOptions o;
  o.info.streamId = "rec";
  o.info.fps = 30.0f;
  std::uint64_t clock = 1'000'000'000;
  o.clock = [&clock] { return clock; };
  wire::StreamWriter writer(tee, o);
  EXPECT_TRUE(writer.wantsBackdrop());  // a recorder takes everything
  PolarMap map(360, 90);
  for (std::size_t k = 0; k < map.rgb.size(); ++k) map.rgb[k] = 0.1f * static_cast<float>(k % 97);
  for (int f = 0; f < 3; ++f) {
    ASSERT_TRUE(writer.writeFrame(test::lightsOf(24, 1.0f), clock - 5'000'000).ok());
    ASSERT_TRUE(writer.writeBackdrop(map, clock - 5'000'000).ok());
    clock += 33'333'333;
  }
  ASSERT_TRUE(w.value()->close().ok());
  test::ReadBack back = readAll(p);
  expectSame(back.messages, sent.messages);
  Result<std::unique_ptr<McapReader>> r = McapReader::open(p);
  ASSERT_TRUE(r.ok());
  std::set<std::string> names;
  for (const auto& [id, s] : r.value()->schemas()) names.insert(s.name);
  EXPECT_TRUE(names.count("lightstream.v1.EnvironmentImage"));
  int images = 0;
  for (std::size_t i = 0; i < back.messages.size(); ++i) {
    if (back.messages[i].topic != wire::topicForBackdrop("rec")) continue;
    ++images;
    auto e = wire::decodeEnvironment(wire::bytesOf(back.messages[i].payload));
    ASSERT_TRUE(e.ok()) << e.error();
    EXPECT_EQ(back.publishTimes[i], e->captureTimeNs);
  }
  EXPECT_EQ(images, 3);
}

}  // namespace
}  // namespace ls::record
