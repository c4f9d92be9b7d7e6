// A restarted server with another light count, layer count and method: every attached client
// (listen directly, and listen behind a relay) resumes within 2 s of the new server's first
// frame, takes the new stream's lights within its budget, and reports the segment change once.
#include <chrono>
#include <csignal>
#include <filesystem>
#include <regex>
#include <string>
#include <thread>

#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "cli/cli_util.h"

namespace ls {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;


using test::Background;

// A recorded 256 x 256 synthetic camera sequence: a fast, realistic source.
const fs::path& recording() {
  static const fs::path dir = [] {
    const fs::path d = test::tempDir() / "restart-rec";
    const auto r = test::run("lightstream-server synth " + std::string(LS_DATA_DIR) +
                             "/hdri/park.exr --frames 4 --size 256x256 --out " + d.string());
    EXPECT_EQ(r.status, 0) << r.err;
    return d;
  }();
  return dir;
}

std::string serveArgs(int port, int lights, const std::string& method) {
  const fs::path& d = recording();
  return "lightstream-server serve --source 'files:" + (d / "frame_*.png").string() +
         "' --loop --lens " + (d / "lens.yaml").string() + " --response " +
         (d / "response.yaml").string() + " --bind tcp://127.0.0.1:" + std::to_string(port) +
         " --fps 20 --lights " + std::to_string(lights) + " --method " + method;
}

// Waits until `pattern` appears in the log after `from` characters; the time it took.
std::optional<double> waitFor(const Background& b, const std::regex& pattern, std::size_t from,
                              double seconds) {
  const auto start = Clock::now();
  while (std::chrono::duration<double>(Clock::now() - start).count() < seconds) {
    const std::string log = b.log();
    if (log.size() > from && std::regex_search(log.substr(from), pattern))
      return std::chrono::duration<double>(Clock::now() - start).count();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return std::nullopt;
}

int count(const std::string& s, const std::regex& r) {
  return static_cast<int>(std::distance(std::sregex_iterator(s.begin(), s.end(), r),
                                        std::sregex_iterator()));
}

TEST(RestartCli, ClientsFollowAServerRestartedWithAnotherStream) {
  const int port = test::freeTcpPort(), relayPort = test::freeTcpPort();
  ASSERT_GT(port, 0);
  const fs::path dir = test::tempDir();
  auto server = std::make_unique<Background>(serveArgs(port, 216, "havran"), dir / "serve-a.log");
  Background relay("lightstream-server relay --connect tcp://127.0.0.1:" + std::to_string(port) +
                       " --bind tcp://127.0.0.1:" + std::to_string(relayPort),
                   dir / "relay.log");
  Background direct("lightstream-server listen --connect tcp://127.0.0.1:" + std::to_string(port) +
                        " --lights 72 --timeout 20",
                    dir / "listen-direct.log");
  Background relayed("lightstream-server listen --connect tcp://127.0.0.1:" +
                         std::to_string(relayPort) + " --lights 72 --timeout 20",
                     dir / "listen-relayed.log");
  // The default reader takes the largest cell level within 72 lights (level 2 of 8/24/72/216).
  const std::regex first(R"(lights 72/72 +level 2)");
  ASSERT_TRUE(waitFor(direct, first, 0, 30.0)) << direct.log();
  ASSERT_TRUE(waitFor(relayed, first, 0, 30.0)) << relayed.log();

  // The second server: 24 lights (2 layers) by standard sampling, on the same endpoint.
  EXPECT_EQ(server->stop(), 0);
  const std::size_t directFrom = direct.log().size(), relayedFrom = relayed.log().size();
  // Times from the second server's launch: its first frame, and each client's first frame of
  // the new stream (all 24 lights, which the budget of 72 covers, as its level 1).
  Background second(serveArgs(port, 24, "standard"), dir / "serve-b.log");
  const std::optional<double> tServing = waitFor(second, std::regex("serving "), 0, 30.0);
  ASSERT_TRUE(tServing) << second.log();
  const std::regex resumed(R"(lights 24/24 +level 1)");
  const std::optional<double> tDirect = waitFor(direct, resumed, directFrom, 10.0);
  ASSERT_TRUE(tDirect) << direct.log();
  const std::optional<double> tRelayed = waitFor(relayed, resumed, relayedFrom, 10.0);
  ASSERT_TRUE(tRelayed) << relayed.log();
  const double direct_s = *tServing + *tDirect, relayed_s = *tServing + *tDirect + *tRelayed;
  std::printf("after launch: serving %.2f s; new lights direct by %.2f s, through the relay by "
              "%.2f s\n", *tServing, direct_s, relayed_s);
  EXPECT_LT(direct_s - *tServing, 2.0);
  EXPECT_LT(relayed_s - *tServing, 2.0);

  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (const Background* b : {&direct, &relayed}) {
    const std::string log = b->log();
    // The change is said once (a new StreamInfo), and never again for the same stream.
    EXPECT_EQ(count(log, std::regex("segment 1: ")), 1) << log;
    EXPECT_EQ(count(log, std::regex("segment 2: ")), 0) << log;
    // serve's default --weights both: the layers and the cell levels of the same 24 lights.
    EXPECT_TRUE(std::regex_search(log, std::regex("24 lights in 2 layers( and 2 cells levels)?, standard")))
        << log;
    // No frame of the new stream beyond the budget, none mixing the two.
    EXPECT_EQ(count(log, std::regex(R"(lights 24/216|lights 72/24)")), 0) << log;
  }
  EXPECT_EQ(second.stop(), 0);
}

}  // namespace
}  // namespace ls
