// The official MCAP TypeScript reader (tests/js: @mcap/core + @mcap/nodejs, run with node)
// against our writer: it must open our files with and without zstd, and a file whose summary is
// missing, and agree with our reader on schemas, channels, message counts, log and publish
// times and payload bytes (FNV-1a of every payload); protobufjs decodes every payload with the
// schema the file embeds and finds the same sequence numbers as our decoders.
#include <algorithm>
#include <cstdio>
#include <tuple>

#include <nlohmann/json.hpp>
#include <gtest/gtest.h>

#include "ls/wire/frame.h"
#include "ls/wire/topic.h"
#include "record/record_test_util.h"

namespace ls::record {
namespace {

namespace fs = std::filesystem;

std::uint32_t fnv1a(std::span<const std::uint8_t> b) {
  std::uint32_t h = 0x811c9dc5u;
  for (const std::uint8_t c : b) {
    h ^= c;
    h *= 0x01000193u;
  }
  return h;
}

struct Msg {
  std::string topic;
  std::uint64_t log = 0, publish = 0;
  std::uint32_t sequence = 0;
  std::size_t bytes = 0;
  std::uint32_t hash = 0;
  std::string sequenceField;  ///< the payload's `sequence`, decoded ("" for StreamInfo)
  auto key() const { return std::tie(log, topic, sequence); }
  bool operator<(const Msg& o) const { return key() < o.key(); }
  bool operator==(const Msg& o) const {
    return topic == o.topic && log == o.log && publish == o.publish && sequence == o.sequence &&
           bytes == o.bytes && hash == o.hash && sequenceField == o.sequenceField;
  }
};

// The `sequence` field through our own decoders ("" for StreamInfo, which has none).
std::string sequenceOf(std::string_view topic, std::span<const std::uint8_t> data) {
  switch (wire::parseTopic(topic).kind) {
    case wire::TopicKind::kLayer:
      if (Result<wire::DecodedLayer> d = wire::decodeLayer(data)) return std::to_string(d->meta.sequence);
      return "?";
    case wire::TopicKind::kHeartbeat:
      if (Result<wire::HeartbeatData> d = wire::decodeHeartbeat(data)) return std::to_string(d->sequence);
      return "?";
    case wire::TopicKind::kStats:
      if (Result<wire::StatsData> d = wire::decodeStats(data)) return std::to_string(d->sequence);
      return "?";
    default: return "";
  }
}

std::string run(const std::string& cmd, int& status) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  status = ::pclose(p);
  return out;
}

class JsReader : public ::testing::Test {
 protected:
  void SetUp() override {
    const fs::path js = fs::path(LS_SOURCE_DIR) / "tests/js";
    if (!fs::exists(js / "node_modules/@mcap/core")) {
      GTEST_SKIP() << "tests/js/node_modules is absent (offline set-up?): run `npm ci` in "
                      "tests/js (deploy/install-deps.sh does) to compare with the official "
                      "TypeScript reader";
    }
    int st = 0;
    run("node --version 2>/dev/null", st);
    if (st != 0) GTEST_SKIP() << "node is not installed (deploy/install-deps.sh installs it)";
    script_ = (js / "read_mcap.mjs").string();
  }

  // Both readers on `file`; `expectMode`: "indexed" or "stream".
  void compare(const fs::path& file, const std::string& expectMode) {
    int st = 0;
    const std::string out = run("node " + script_ + " " + file.string() + " 2>&1", st);
    ASSERT_EQ(st, 0) << out;
    const nlohmann::json j = nlohmann::json::parse(out, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << out.substr(0, 500);
    EXPECT_EQ(j["mode"], expectMode);

    Result<std::unique_ptr<McapReader>> r = McapReader::open(file);
    ASSERT_TRUE(r.ok()) << r.error();
    std::vector<Msg> ours;
    const McapReadResult res = r.value()->read([&](const McapMessageView& m) {
      ours.push_back({m.channel->topic, m.logTimeNs, m.publishTimeNs, m.sequence, m.data.size(),
                      fnv1a(m.data), sequenceOf(m.channel->topic, m.data)});
      return true;
    });
    EXPECT_EQ(res.badChunks, 0u);
    // Schemas and channels.
    std::map<std::uint16_t, std::string> schemaNames;
    for (const auto& s : j["schemas"]) {
      const auto id = s["id"].get<std::uint16_t>();
      ASSERT_TRUE(r.value()->schemas().contains(id));
      const McapSchema& mine = r.value()->schemas().at(id);
      EXPECT_EQ(s["name"], mine.name);
      EXPECT_EQ(s["encoding"], "protobuf");
      EXPECT_EQ(s["hash"].get<std::uint32_t>(), fnv1a(wire::bytesOf(mine.data)));
      EXPECT_EQ(mine.data, lightstreamDescriptorSet());
      schemaNames[id] = mine.name;
    }
    EXPECT_EQ(j["schemas"].size(), r.value()->schemas().size());
    EXPECT_EQ(j["channels"].size(), r.value()->channels().size());
    for (const auto& c : j["channels"]) {
      const auto id = c["id"].get<std::uint16_t>();
      ASSERT_TRUE(r.value()->channels().contains(id));
      const McapChannel& mine = r.value()->channels().at(id);
      EXPECT_EQ(c["topic"], mine.topic);
      EXPECT_EQ(c["message_encoding"], "protobuf");
      EXPECT_EQ(schemaNames[c["schema_id"].get<std::uint16_t>()], schemaNameForTopic(mine.topic));
    }
    // Messages (the indexed reader orders by log time: compare in (log time, topic, seq) order).
    std::vector<Msg> theirs;
    for (const auto& m : j["messages"]) {
      theirs.push_back({m["topic"].get<std::string>(),
                        std::stoull(m["log_time"].get<std::string>()),
                        std::stoull(m["publish_time"].get<std::string>()),
                        m["sequence"].get<std::uint32_t>(), m["bytes"].get<std::size_t>(),
                        m["hash"].get<std::uint32_t>(),
                        m["decoded_sequence"].is_null()
                            ? std::string()
                            : m["decoded_sequence"].get<std::string>()});
    }
    ASSERT_EQ(j["message_count"].get<std::size_t>(), ours.size());
    EXPECT_EQ(j["decode_errors"].get<int>(), 0) << "protobufjs could not decode with the schema";
    std::sort(ours.begin(), ours.end());
    std::sort(theirs.begin(), theirs.end());
    ASSERT_EQ(theirs.size(), ours.size());
    for (std::size_t i = 0; i < ours.size(); ++i) ASSERT_TRUE(theirs[i] == ours[i]) << i;
    std::map<std::string, std::size_t> counts;
    for (const Msg& m : ours) ++counts[m.topic];
    for (const auto& [topic, n] : counts) EXPECT_EQ(j["counts"][topic].get<std::size_t>(), n);
    ASSERT_GT(ours.size(), 100u);
  }

  std::string script_;
};

TEST_F(JsReader, AgreesOnAZstdTake) {
  McapWriterOptions o;
  o.chunkBytes = 16 << 10;
  const fs::path p = test::tempDir() / "js-zstd.mcap";
  (void)test::makeTake(p, o, 90, 256);
  compare(p, "indexed");
}

TEST_F(JsReader, AgreesOnAnUncompressedTake) {
  McapWriterOptions o;
  o.zstd = false;
  o.chunkBytes = 16 << 10;
  const fs::path p = test::tempDir() / "js-none.mcap";
  (void)test::makeTake(p, o, 90, 256);
  compare(p, "indexed");
}

// A killed recorder's file: whole chunks, no DataEnd, no summary, no footer.
TEST_F(JsReader, ReadsAFileWithoutSummary) {
  McapWriterOptions o;
  o.chunkBytes = 16 << 10;
  const fs::path p = test::tempDir() / "js-open.mcap";
  const fs::path cut = test::tempDir() / "js-nosummary.mcap";
  {
    Result<std::unique_ptr<McapWriter>> w = McapWriter::open(p, o);
    ASSERT_TRUE(w.ok());
    test::Take take;
    std::uint64_t clock = 1'000'000'000;
    test::writeFrames(*w.value(), take, 90, 256, clock);
    ASSERT_TRUE(w.value()->flush());
    fs::copy_file(p, cut, fs::copy_options::overwrite_existing);
  }
  compare(cut, "stream");
}

}  // namespace
}  // namespace ls::record
