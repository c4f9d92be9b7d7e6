// The generic MCAP layer alone (ls/record/mcap_file.h): no lightstream topic, schema or type.
// A writer's schemas, channels, messages and metadata read back as written; a file cut in the
// middle is recovered to its whole chunks with the layer's hooks; failures carry their codes.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ls/record/mcap_file.h"
#include "record/record_test_util.h"

namespace ls::mcap {
namespace {

std::vector<std::uint8_t> bytes(const std::string& s) { return {s.begin(), s.end()}; }

void writeFile(const std::filesystem::path& p, WriterOptions o, int messages) {
  Result<std::unique_ptr<Writer>> w = Writer::open(p, o);
  ASSERT_TRUE(w.ok()) << w.error();
  Writer& writer = *w.value();
  const std::uint16_t json = writer.addSchema("Pose", "jsonschema", R"({"type":"object"})");
  EXPECT_EQ(writer.addSchema("Pose", "jsonschema", R"({"type":"object"})"), json);  // same: same id
  const std::optional<std::uint16_t> a = writer.addChannel("/robot/pose", json, "json", {{"k", "v"}});
  const std::optional<std::uint16_t> b = writer.addChannel("/raw", 0, "application/octet-stream");
  ASSERT_TRUE(a && b);
  EXPECT_EQ(writer.addChannel("/robot/pose", json, "json"), a);
  EXPECT_FALSE(writer.addChannel("/bad", 99, "json"));  // no such schema
  for (int i = 0; i < messages; ++i) {
    const std::uint64_t t = 1'000'000 * static_cast<std::uint64_t>(i);
    ASSERT_TRUE(writer.write(*a, bytes("{\"x\":" + std::to_string(i) + "}"), t, t + 5));
    if (i % 3 == 0) {
      ASSERT_TRUE(writer.write(*b, bytes(std::string(100, static_cast<char>(i))), t, t));
    }
    if (i == messages / 2) {
      ASSERT_TRUE(writer.writeMetadata("note", {{"at", std::to_string(i)}}));
    }
  }
  ASSERT_TRUE(writer.close().ok());
  EXPECT_FALSE(writer.write(*a, bytes("late"), 0, 0));  // after close: refused, counted
  EXPECT_EQ(writer.counters().dropped, 1u);
}

TEST(McapFile, WritesAndReadsBackWithoutLightstreamTypes) {
  const auto p = record::test::tempDir() / "generic.mcap";
  WriterOptions o;
  o.chunkBytes = 2000;
  o.library = "generic-test";
  o.profile = "x";
  writeFile(p, o, 100);
  Result<std::unique_ptr<Reader>> r = Reader::open(p);
  ASSERT_TRUE(r.ok()) << r.error();
  Reader& reader = *r.value();
  EXPECT_TRUE(reader.hasSummary());
  EXPECT_EQ(reader.library(), "generic-test");
  EXPECT_EQ(reader.profile(), "x");
  ASSERT_EQ(reader.schemas().size(), 1u);
  EXPECT_EQ(reader.schemas().begin()->second.encoding, "jsonschema");
  ASSERT_EQ(reader.channels().size(), 2u);
  EXPECT_EQ(reader.channels().at(0).metadata.at("k"), "v");
  ASSERT_TRUE(reader.statistics());
  EXPECT_EQ(reader.statistics()->messageCount, 100u + 34u);
  EXPECT_GT(reader.chunkIndexes().size(), 3u);  // closed at 2000 bytes
  ASSERT_EQ(reader.metadata().size(), 1u);
  EXPECT_EQ(reader.metadata()[0].values.at("at"), "50");
  int poses = 0;
  const ReadResult res = reader.read([&](const MessageView& m) {
    if (m.channel->topic == "/robot/pose") {
      EXPECT_EQ(std::string(m.data.begin(), m.data.end()), "{\"x\":" + std::to_string(poses) + "}");
      EXPECT_EQ(m.sequence, static_cast<std::uint32_t>(poses));
      EXPECT_EQ(m.publishTimeNs, m.logTimeNs + 5);
      ++poses;
    }
    return true;
  });
  EXPECT_EQ(poses, 100);
  EXPECT_TRUE(res.complete);
  EXPECT_EQ(res.badChunks, 0u);
}

TEST(McapFile, RecoverKeepsTheWholeChunksOfACutFile) {
  const auto dir = record::test::tempDir();
  WriterOptions o;
  o.chunkBytes = 1500;
  writeFile(dir / "whole.mcap", o, 200);
  std::string data = record::test::readFile(dir / "whole.mcap");
  data.resize(data.size() / 2);
  record::test::writeFile(dir / "cut.mcap", data);
  int copied = 0;
  bool closing = false;
  RecoverHooks hooks;
  hooks.keepMetadata = [](const Metadata& m) { return m.name != "note"; };
  hooks.onMessage = [&](const MessageView&) { ++copied; };
  hooks.beforeClose = [&](Writer& w, const RecoverReport& rep) {
    closing = true;
    EXPECT_GT(rep.lostBytes, 0u);
    EXPECT_TRUE(w.writeMetadata("recovered", {{"from", "cut.mcap"}}));
  };
  Result<RecoverReport> rep = recover(dir / "cut.mcap", dir / "fixed.mcap", {}, hooks);
  ASSERT_TRUE(rep.ok()) << rep.error();
  EXPECT_TRUE(closing);
  EXPECT_GT(rep->messages, 40u);
  EXPECT_LT(rep->messages, 200u + 67u);  // the whole file has 267
  EXPECT_EQ(static_cast<std::uint64_t>(copied), rep->messages);
  Result<std::unique_ptr<Reader>> r = Reader::open(dir / "fixed.mcap");
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r.value()->hasSummary());
  EXPECT_EQ(r.value()->statistics()->messageCount, rep->messages);
  EXPECT_EQ(r.value()->schemas().begin()->second.name, "Pose");  // copied from the input
  for (const Metadata& m : r.value()->metadata()) EXPECT_NE(m.name, "note");
  EXPECT_EQ(r.value()->metadata().back().name, "recovered");
  // Recovering onto the input is refused.
  EXPECT_EQ(recover(dir / "cut.mcap", dir / "cut.mcap").code(), ErrorCode::kInvalidArgument);
}

TEST(McapFile, FailuresCarryTheirCodes) {
  const auto dir = record::test::tempDir();
  EXPECT_EQ(Reader::open(dir / "absent.mcap").code(), ErrorCode::kNotFound);
  record::test::writeFile(dir / "plain.txt", "not an mcap file, just text");
  EXPECT_EQ(Reader::open(dir / "plain.txt").code(), ErrorCode::kCorrupt);
  EXPECT_EQ(Reader::open(dir).code(), ErrorCode::kInvalidArgument);  // not a regular file
  EXPECT_EQ(Writer::open(dir / "no" / "such" / "dir.mcap").code(), ErrorCode::kNotFound);
}

}  // namespace
}  // namespace ls::mcap
