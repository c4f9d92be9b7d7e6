// Command-line hardening (issue 9): secure default binds, signals at any moment, listen --json
// written as it goes and valid after SIGINT. Loopback only.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <regex>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "cli/cli_util.h"
#include "ls/lightjson/light_json.h"

namespace ls {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;


using test::Background;

std::string synthSource() { return "'synth:" + std::string(LS_DATA_DIR) + "/hdri/park.exr'"; }

std::string serveArgs(const std::string& bind) {
  return "lightstream-server serve --source " + synthSource() + " --bind " + bind +
         " --fps 20 --lights 72";
}

// Row 17: `serve` with no --bind bound every interface without security.
TEST(HardeningCli, ServeAndRelayBindLoopbackByDefault) {
  const test::RunResult serve = test::run("lightstream-server serve --help");
  EXPECT_NE(serve.out.find("tcp://127.0.0.1:5555"), std::string::npos) << serve.out;
  const test::RunResult relay = test::run("lightstream-server relay --help");
  EXPECT_NE(relay.out.find("tcp://127.0.0.1:5556"), std::string::npos) << relay.out;
}

TEST(HardeningCli, AnOpenBindWithoutCurveNeedsInsecure) {
  const test::RunResult serve = test::run(serveArgs("'tcp://*:0'") + " --frames 1");
  EXPECT_NE(serve.status, 0);
  EXPECT_NE(serve.err.find("--insecure"), std::string::npos) << serve.err;
  const test::RunResult relay =
      test::run("lightstream-server relay --connect tcp://127.0.0.1:1 --bind tcp://0.0.0.0:0");
  EXPECT_NE(relay.status, 0);
  EXPECT_NE(relay.err.find("--insecure"), std::string::npos) << relay.err;
  // With --insecure it runs (and says so).
  const test::RunResult open =
      test::run(serveArgs("'tcp://*:0'") + " --frames 2 --insecure");
  EXPECT_EQ(open.status, 0) << open.err;
  EXPECT_NE(open.err.find("without CURVE"), std::string::npos) << open.err;
}

// Row 13: SIGINT to listen --json left no file at all. Now the file is written as frames arrive
// and closed on the signal: a valid sequence JSON with every frame received.
TEST(HardeningCli, SigintLeavesAValidJsonWithEverythingSoFar) {
  const int port = test::freeTcpPort();
  ASSERT_GT(port, 0);
  const fs::path dir = test::tempDir();
  const std::string endpoint = "tcp://127.0.0.1:" + std::to_string(port);
  Background server(serveArgs(endpoint), dir / "hard-serve.log");
  const fs::path json = dir / "hard-listen.json";
  Background listen("lightstream-server listen --connect " + endpoint + " --json " +
                        json.string() + " --timeout 20",
                    dir / "hard-listen.log");
  ASSERT_TRUE(listen.waitFor(std::regex("seq [0-9]+.*\\n(.*\\n)*seq [0-9]+.*\\n(.*\\n)*seq "), 20))
      << listen.log();
  // The file grows while listen runs (frames are written as they arrive).
  EXPECT_GT(fs::file_size(json), 100u);
  listen.signal(SIGINT);
  EXPECT_EQ(listen.wait(), 0) << listen.log();
  EXPECT_NE(listen.log().find("stopped by signal"), std::string::npos) << listen.log();
  Result<std::vector<LightFrame>> frames = readSequenceJson(json);
  ASSERT_TRUE(frames.ok()) << frames.error();
  EXPECT_GE(frames->size(), 3u);
  for (const LightFrame& f : frames.value()) EXPECT_EQ(f.lights.size(), 72u);
  server.signal(SIGTERM);
  EXPECT_EQ(server.wait(), 0) << server.log();
}

// Signals at any moment end with a log line and exit 0: during start-up (at 400 ms the synthetic
// camera is still being opened: "stopped by signal during start-up"), and while running. The
// first ~150 ms are the dynamic loader's, before any code of ours (the handler is installed in
// static initialisation, the earliest point a program has).
TEST(HardeningCli, SigtermDuringStartUpOrRunningExitsZero) {
  const fs::path dir = test::tempDir();
  for (int delayMs : {400, 2000}) {
    const int port = test::freeTcpPort();
    Background server(serveArgs("tcp://127.0.0.1:" + std::to_string(port)),
                      dir / ("hard-sig-" + std::to_string(delayMs) + ".log"));
    std::this_thread::sleep_for(std::chrono::milliseconds(delayMs));
    server.signal(SIGTERM);
    EXPECT_EQ(server.wait(), 0) << "after " << delayMs << " ms:\n" << server.log();
    EXPECT_TRUE(std::regex_search(server.log(), std::regex("stopped")))
        << "after " << delayMs << " ms:\n" << server.log();
  }
  const int up = test::freeTcpPort(), down = test::freeTcpPort();
  Background relay("lightstream-server relay --connect tcp://127.0.0.1:" + std::to_string(up) +
                       " --bind tcp://127.0.0.1:" + std::to_string(down),
                   dir / "hard-sig-relay.log");
  ASSERT_TRUE(relay.waitFor(std::regex("relaying"), 10)) << relay.log();
  relay.signal(SIGINT);
  EXPECT_EQ(relay.wait(), 0) << relay.log();
  EXPECT_NE(relay.log().find("relay stopped by signal"), std::string::npos) << relay.log();
}

}  // namespace
}  // namespace ls
