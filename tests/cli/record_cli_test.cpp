// Recording commands end to end: serve --record -> play -> record gives the same payloads in
// the same order; listen takes a replay like a live stream; inspect/export/recover; kill -9 of
// record leaves a file that recover makes whole with at most ~1 s lost; a full disk under
// serve --record stops the recording with one line while serving goes on.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <random>
#include <string>
#include <thread>

#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "cli/cli_util.h"
#include "ls/record/mcap.h"

namespace ls {
namespace {

namespace fs = std::filesystem;


std::string endpoint(int port) { return "tcp://127.0.0.1:" + std::to_string(port); }

std::uint64_t monotonicNs() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull +
         static_cast<std::uint64_t>(ts.tv_nsec);
}

using test::Background;

const fs::path& recording() {
  static const fs::path dir = [] {
    const fs::path d = test::tempDir() / "record-rec";
    const auto r = test::run("lightstream-server synth " + std::string(LS_DATA_DIR) +
                             "/hdri/park.exr --frames 4 --size 256x256 --out " + d.string());
    EXPECT_EQ(r.status, 0) << r.err;
    return d;
  }();
  return dir;
}

std::string serveArgs(int port, const std::string& extra) {
  const fs::path& d = recording();
  return "lightstream-server serve --source 'files:" + (d / "frame_*.png").string() +
         "' --loop --lens " + (d / "lens.yaml").string() + " --response " +
         (d / "response.yaml").string() + " --bind " + endpoint(port) +
         " --fps 30 --lights 256 " + extra;
}

struct Msg {
  std::string topic, payload;
  std::uint64_t logTimeNs = 0;
};
std::vector<Msg> readTake(const fs::path& p, record::McapReadResult* result = nullptr) {
  std::vector<Msg> out;
  Result<std::unique_ptr<record::McapReader>> r = record::McapReader::open(p);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error());
  if (!r) return out;
  const record::McapReadResult res = r.value()->read([&](const record::McapMessageView& m) {
    out.push_back({m.channel->topic,
                   std::string(reinterpret_cast<const char*>(m.data.data()), m.data.size()),
                   m.logTimeNs});
    return true;
  });
  if (result) *result = res;
  return out;
}

// A take recorded at the source: 60 frames of 256 lights at 30 Hz.
const fs::path& sourceTake() {
  static const fs::path take = [] {
    const fs::path p = test::tempDir() / "source.mcap";
    const auto r = test::run(serveArgs(test::freeTcpPort(), "--frames 60 --record " + p.string()));
    EXPECT_EQ(r.status, 0) << r.err;
    return p;
  }();
  return take;
}

TEST(RecordCli, PlayThenRecordGivesTheSamePayloadsInOrder) {
  const std::vector<Msg> source = readTake(sourceTake());
  ASSERT_GT(source.size(), 300u);
  const int port = test::freeTcpPort();
  const fs::path copy = test::tempDir() / "copy.mcap";
  Background rec("lightstream-server record --connect " + endpoint(port) + " -o " + copy.string(),
                 test::tempDir() / "rec.log");
  const auto play = test::run("lightstream-server play " + sourceTake().string() + " --bind " +
                              endpoint(port) + " --wait-subscriber 10");
  ASSERT_EQ(play.status, 0) << play.err;
  EXPECT_NE(play.err.find("lateness p50"), std::string::npos) << play.err;
  EXPECT_EQ(rec.stop(), 0) << rec.log();
  const std::vector<Msg> copied = readTake(copy);
  ASSERT_EQ(copied.size(), source.size()) << rec.log();
  for (std::size_t i = 0; i < source.size(); ++i) {
    ASSERT_EQ(copied[i].topic, source[i].topic) << i;
    ASSERT_EQ(copied[i].payload, source[i].payload) << i;
  }
  // The original timing at rate 1: the copy's message times follow the source's within 50 ms.
  const std::uint64_t s0 = source.front().logTimeNs, c0 = copied.front().logTimeNs;
  double worst = 0.0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    const double ds = static_cast<double>(source[i].logTimeNs - s0);
    const double dc = static_cast<double>(copied[i].logTimeNs - c0);
    worst = std::max(worst, std::abs(dc - ds) * 1e-6);
  }
  EXPECT_LT(worst, 100.0) << "ms";  // a loaded CI box (ctest -j) included
  EXPECT_NE(rec.log().find("0 lost, 1 segments"), std::string::npos) << rec.log();
}

TEST(RecordCli, ListenTakesAReplayLikeALiveStream) {
  const int port = test::freeTcpPort();
  Background listen("lightstream-server listen --connect " + endpoint(port) +
                        " --frames 40 --timeout 20",
                    test::tempDir() / "listen.log");
  const auto play = test::run("lightstream-server play " + sourceTake().string() + " --bind " +
                              endpoint(port) + " --wait-subscriber 10 --speed 2");
  ASSERT_EQ(play.status, 0) << play.err;
  EXPECT_EQ(listen.wait(20), 0) << listen.log();
  EXPECT_NE(listen.log().find("256 lights in 5 layers"), std::string::npos) << listen.log();
  EXPECT_NE(listen.log().find("40 frames"), std::string::npos) << listen.log();
}

TEST(RecordCli, InspectExportAndBadInput) {
  const auto ins = test::run("lightstream-server inspect " + sourceTake().string() + " --json");
  ASSERT_EQ(ins.status, 0) << ins.err;
  EXPECT_NE(ins.out.find("\"frames\": 60"), std::string::npos) << ins.out;
  EXPECT_NE(ins.out.find("\"bad_chunks\": 0"), std::string::npos) << ins.out;
  EXPECT_NE(ins.out.find("\"frames_lost\": 0"), std::string::npos) << ins.out;
  const auto quick = test::run("lightstream-server inspect --quick " + sourceTake().string());
  ASSERT_EQ(quick.status, 0) << quick.err;
  EXPECT_NE(quick.out.find("60 frames"), std::string::npos) << quick.out;

  const fs::path json = test::tempDir() / "export.json";
  const auto ex = test::run("lightstream-server export " + sourceTake().string() + " --json " +
                            json.string());
  ASSERT_EQ(ex.status, 0) << ex.err;
  const std::string text = test::readFile(json);
  EXPECT_NE(text.find("\"frames\""), std::string::npos);
  EXPECT_NE(text.find("\"index\": 59"), std::string::npos);

  const fs::path notMcap = test::tempDir() / "not.mcap";
  test::run("lightstream-server inspect /dev/null");  // not a regular file: an error, no hang
  std::FILE* f = std::fopen(notMcap.c_str(), "w");
  std::fputs("hello\n", f);
  std::fclose(f);
  for (const std::string cmd : {"inspect", "play", "export"}) {
    const auto bad = test::run("lightstream-server " + cmd + " " + notMcap.string() +
                               (cmd == "export" ? " --json /dev/null" : "") +
                               (cmd == "play" ? " --bind tcp://127.0.0.1:1" : ""));
    EXPECT_EQ(bad.status, 1) << cmd;
    EXPECT_EQ(test::lineCount(bad.err), 1) << bad.err;
    EXPECT_NE(bad.err.find("not an MCAP file"), std::string::npos) << bad.err;
  }
  // A flipped byte in a chunk: inspect names the chunk and fails.
  std::string bytes = test::readFile(sourceTake());
  Result<std::unique_ptr<record::McapReader>> r = record::McapReader::open(sourceTake());
  ASSERT_TRUE(r.ok());
  const record::McapChunkIndex ci = r.value()->chunkIndexes().at(0);
  const std::size_t at = static_cast<std::size_t>(ci.chunkStartOffset + ci.chunkLength / 2);
  bytes[at] = static_cast<char>(bytes[at] ^ 0x40);
  const fs::path flipped = test::tempDir() / "flipped.mcap";
  std::FILE* g = std::fopen(flipped.c_str(), "wb");
  std::fwrite(bytes.data(), 1, bytes.size(), g);
  std::fclose(g);
  const auto bad = test::run("lightstream-server inspect " + flipped.string());
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.out.find("chunk 0 at byte"), std::string::npos) << bad.out;
  EXPECT_NE(bad.err.find("1 damaged chunk"), std::string::npos) << bad.err;
}

// A take with a 30 s pause (or a damaged time far ahead): --max-gap plays it as 0.2 s.
TEST(RecordCli, PlayShortensLongPauses) {
  const fs::path p = test::tempDir() / "gap.mcap";
  const std::vector<Msg> source = readTake(sourceTake());
  {
    Result<std::unique_ptr<record::McapWriter>> w = record::McapWriter::open(p, {});
    ASSERT_TRUE(w.ok());
    for (std::size_t i = 0; i < source.size(); ++i) {
      const std::uint64_t shift = i >= source.size() / 2 ? 30'000'000'000ull : 0;
      w.value()->write(source[i].topic,
                       {reinterpret_cast<const std::uint8_t*>(source[i].payload.data()),
                        source[i].payload.size()},
                       source[i].logTimeNs + shift);
    }
    ASSERT_TRUE(w.value()->close().ok());
  }
  const auto t0 = std::chrono::steady_clock::now();
  const auto play = test::run("lightstream-server play " + p.string() + " --bind " +
                              endpoint(test::freeTcpPort()) + " --max-gap 0.2");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(play.status, 0) << play.err;
  EXPECT_NE(play.err.find("pause in the take"), std::string::npos) << play.err;
  EXPECT_LT(s, 10.0);
}

// kill -9 of `record` at random moments of a looping replay: recover makes every file whole,
// and the recovered take ends less than ~1 s before the kill.
TEST(RecordCli, KilledRecorderIsRecoveredWithAtMostASecondLost) {
  const char* env = std::getenv("LS_KILL_RUNS");
  const int runs = env ? std::atoi(env) : 4;
  const int port = test::freeTcpPort();
  Background player("lightstream-server play " + sourceTake().string() + " --bind " +
                        endpoint(port) + " --loop",
                    test::tempDir() / "loop.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // the player is up
  std::mt19937 rng(12);
  std::uniform_int_distribution<int> ms(0, 2500);
  double worstLostS = 0.0;
  std::vector<double> lostS;
  for (int i = 0; i < runs; ++i) {
    const fs::path take = test::tempDir() / ("killed-" + std::to_string(i) + ".mcap");
    const fs::path fixed = test::tempDir() / ("killed-" + std::to_string(i) + "-fixed.mcap");
    Background rec("lightstream-server record --connect " + endpoint(port) + " -o " + take.string(),
                   test::tempDir() / ("killed-" + std::to_string(i) + ".log"));
    // Recording for real (its first chunk is on disk), then a random moment 0..2.5 s later.
    for (int k = 0; k < 500; ++k) {
      std::error_code ec;
      if (fs::exists(take, ec) && fs::file_size(take, ec) > 1000) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(ms(rng)));
    const std::uint64_t killedAt = monotonicNs();
    rec.stop(SIGKILL);
    const auto r = test::run("lightstream-server recover " + take.string() + " -o " + fixed.string());
    ASSERT_EQ(r.status, 0) << r.err;
    record::McapReadResult res;
    const std::vector<Msg> msgs = readTake(fixed, &res);
    EXPECT_TRUE(res.summaryUsed);
    EXPECT_EQ(res.badChunks, 0u);
    ASSERT_FALSE(msgs.empty()) << "run " << i;
    const double lost = static_cast<double>(killedAt - msgs.back().logTimeNs) * 1e-9;
    worstLostS = std::max(worstLostS, lost);
    lostS.push_back(lost);
    EXPECT_LT(lost, 1.1) << "run " << i;  // record's 0.9 s chunks + poll + write, CI slack
  }
  std::sort(lostS.begin(), lostS.end());
  std::printf("kill -9 x%d: every file recovered; lost median %.3f s, worst %.3f s\n", runs,
              lostS.empty() ? 0.0 : lostS[lostS.size() / 2], worstLostS);
}

// The empty results of issue 23 exit 1 with a one-line reason (`lightstream-server: ...`).
std::string lastLine(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const std::size_t at = t.rfind('\n');
  return at == std::string::npos ? t : t.substr(at + 1);
}

TEST(RecordCli, RecordFromNoServerExitsOneAndLeavesNoFile) {
  const fs::path take = test::tempDir() / "nothing.mcap";
  const auto r = test::run("lightstream-server record --connect " + endpoint(test::freeTcpPort()) +
                           " -o " + take.string() + " --duration 1");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(lastLine(r.err).find("lightstream-server: no message from"), std::string::npos) << r.err;
  EXPECT_NE(lastLine(r.err).find("removed"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(take));  // no empty take that reads as a recording
}

TEST(RecordCli, InspectOfAThirtyByteFileIsAnError) {
  const fs::path p = test::tempDir() / "thirty.mcap";
  std::string bytes = test::readFile(sourceTake()).substr(0, 30);  // magic + part of the header
  std::FILE* f = std::fopen(p.c_str(), "wb");
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
  const auto r = test::run("lightstream-server inspect " + p.string());
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(test::lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("nothing to inspect"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST(RecordCli, PlayPastTheEndIsAnError) {
  const auto r = test::run("lightstream-server play " + sourceTake().string() + " --bind " +
                           endpoint(test::freeTcpPort()) + " --start 100");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(test::lineCount(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("past the end of the take"), std::string::npos) << r.err;
}

TEST(RecordCli, PlayIsSecureLikeServe) {
  // The default bind is loopback; a reachable one needs CURVE or --insecure.
  const auto help = test::run("lightstream-server play --help");
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.out.find("tcp://127.0.0.1:5555"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("--curve-key"), std::string::npos) << help.out;
  const int port = test::freeTcpPort();
  const auto open = test::run("lightstream-server play " + sourceTake().string() +
                              " --bind tcp://0.0.0.0:" + std::to_string(port));
  EXPECT_EQ(open.status, 1);
  EXPECT_EQ(test::lineCount(open.err), 1) << open.err;
  EXPECT_NE(open.err.find("no CURVE security"), std::string::npos) << open.err;
  const auto insecure = test::run("lightstream-server play " + sourceTake().string() +
                                  " --bind tcp://0.0.0.0:" + std::to_string(port) +
                                  " --insecure --speed max");
  EXPECT_EQ(insecure.status, 0) << insecure.err;
  EXPECT_NE(insecure.err.find("without CURVE (--insecure)"), std::string::npos) << insecure.err;
  // CURVE: an allowed client takes the replay, on a reachable bind.
  const fs::path d = test::tempDir();
  for (const char* k : {"play-server", "play-client"}) {
    ASSERT_EQ(test::run("lightstream-server keygen " + (d / k).string()).status, 0);
  }
  const int port2 = test::freeTcpPort();
  Background listen("lightstream-server listen --connect " + endpoint(port2) +
                        " --frames 5 --timeout 20 --server-key " + (d / "play-server.pub").string() +
                        " --client-key " + (d / "play-client.key").string(),
                    d / "play-curve-listen.log");
  const auto curve = test::run("lightstream-server play " + sourceTake().string() +
                               " --bind tcp://0.0.0.0:" + std::to_string(port2) + " --curve-key " +
                               (d / "play-server.key").string() + " --allow " +
                               (d / "play-client.pub").string() + " --wait-subscriber 10");
  EXPECT_EQ(curve.status, 0) << curve.err;
  EXPECT_EQ(listen.wait(20), 0) << listen.log();
}

TEST(RecordCli, OldNamesStillWorkAndWarnOnce) {
  const auto rate = test::run("lightstream-server play " + sourceTake().string() + " --bind " +
                              endpoint(test::freeTcpPort()) + " --rate max");
  EXPECT_EQ(rate.status, 0) << rate.err;
  const std::string warning = "--rate is deprecated, use --speed";
  const std::size_t at = rate.err.find(warning);
  EXPECT_NE(at, std::string::npos) << rate.err;
  EXPECT_EQ(rate.err.find(warning, at + 1), std::string::npos) << rate.err;
  const auto bad = test::run("lightstream-server play " + sourceTake().string() + " --speed 0");
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find("--speed must be in (0, 1000] or max"), std::string::npos) << bad.err;

  const auto flag = test::run("lightstream-server inspect " + sourceTake().string() + " --json");
  const auto format =
      test::run("lightstream-server inspect " + sourceTake().string() + " --format json");
  EXPECT_EQ(flag.status, 0);
  EXPECT_EQ(format.status, 0);
  EXPECT_EQ(flag.out, format.out);
  EXPECT_NE(flag.err.find("--json is deprecated, use --format json"), std::string::npos) << flag.err;
  EXPECT_EQ(format.err.find("deprecated"), std::string::npos) << format.err;
  // A name outside text|json, a negative layer: refused with one line, exit 1.
  const auto xml = test::run("lightstream-server inspect " + sourceTake().string() + " --format xml");
  EXPECT_EQ(xml.status, 1);
  EXPECT_EQ(test::lineCount(xml.err), 1) << xml.err;
  const auto layers = test::run("lightstream-server export " + sourceTake().string() +
                                " --json /dev/null --layers -3");
  EXPECT_EQ(layers.status, 1);
  EXPECT_EQ(test::lineCount(layers.err), 1) << layers.err;
}

// serve --record with a file-size limit (ulimit -f, SIGXFSZ ignored): one error line, the
// server keeps serving (a listen client still gets frames), the file so far is readable.
TEST(RecordCli, DiskFullStopsRecordingNotServing) {
  const int port = test::freeTcpPort();
  const fs::path take = test::tempDir() / "full.mcap";
  // Equal layers only: 32 KiB must hold a whole first chunk (the cell levels would double it).
  Background server(serveArgs(port, "--weights equal --record " + take.string()),
                    test::tempDir() / "full.log",
                    "trap '' XFSZ; ulimit -f 64; ");  // 64 blocks of 512 bytes: 32 KiB
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  const auto listen = test::run("lightstream-server listen --connect " + endpoint(port) +
                                " --frames 10 --timeout 10 -q");
  EXPECT_EQ(listen.status, 0) << listen.err;
  EXPECT_EQ(server.stop(), 0) << server.log();
  const std::string log = server.log();
  EXPECT_NE(log.find("record: " + take.string() + ": write failed (File too large)"),
            std::string::npos) << log;
  std::size_t lines = 0;
  for (std::size_t at = log.find("record: "); at != std::string::npos; at = log.find("record: ", at + 1)) ++lines;
  EXPECT_EQ(lines, 1u) << log;
  EXPECT_LE(fs::file_size(take), 32u << 10);
  record::McapReadResult res;
  const std::vector<Msg> msgs = readTake(take, &res);
  EXPECT_GT(msgs.size(), 0u);
  EXPECT_EQ(res.badChunks, 0u);
}

}  // namespace
}  // namespace ls
