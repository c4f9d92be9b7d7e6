// serve / listen / relay / keygen as a user runs them, on loopback: frames arrive, a light
// budget takes exactly N lights, layer filtering saves bytes, CURVE keeps strangers out, a relay
// forwards, and SIGTERM stops the server cleanly.
#include <csignal>
#include <filesystem>
#include <string>
#include <cstdlib>
#include <thread>

#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/cli_util.h"

namespace ls {
namespace {

namespace fs = std::filesystem;
using test::run;

using test::Background;

// A command that binds tcp://127.0.0.1:* (a port the kernel picks, so tests never collide) and
// the endpoint it reports in its log: `pattern`'s first group.
struct Bound {
  Background process;
  std::string endpoint;
  Bound(const std::string& args, const fs::path& log, const std::string& pattern)
      : process(args, log) {
    endpoint = test::waitForEndpoint(log, pattern).value_or("");
    EXPECT_FALSE(endpoint.empty()) << "no endpoint reported:\n" << test::readFile(log);
  }
};
constexpr const char* kServing = "serving .* on (tcp://[0-9.]+:[0-9]+)";
constexpr const char* kRelaying = "relaying .* -> (tcp://[0-9.]+:[0-9]+)";
constexpr const char* kAnyPort = "'tcp://127.0.0.1:*'";

// A recorded 256 x 256 synthetic camera sequence: a fast, realistic source.
const fs::path& recording() {
  static const fs::path dir = [] {
    const fs::path d = test::tempDir() / "stream-rec";
    const auto r = run("lightstream-server synth " + std::string(LS_DATA_DIR) +
                       "/hdri/park.exr --frames 4 --size 256x256 --out " + d.string());
    EXPECT_EQ(r.status, 0) << r.err;
    return d;
  }();
  return dir;
}

std::string serveArgs(const std::string& extra = "", int lights = 648) {
  const fs::path& d = recording();
  return "lightstream-server serve --source 'files:" + (d / "frame_*.png").string() +
         "' --loop --lens " + (d / "lens.yaml").string() + " --response " +
         (d / "response.yaml").string() + " --bind " + kAnyPort + " --fps 30 --lights " + std::to_string(lights) + " " + extra;
}


TEST(StreamCli, ListenTakesExactlyTheLightsItAsksFor) {
  Bound server(serveArgs(), test::tempDir() / "serve1.log", kServing);
  ASSERT_FALSE(server.endpoint.empty());
  const fs::path json = test::tempDir() / "listen1.json";
  // The equal layers give exactly the first N lights (a progressive prefix); the default
  // reader would take the largest cell level within N instead (RelayForwards checks it).
  const auto r = run("lightstream-server listen --connect " + server.endpoint +
                     " --weights equal --lights 100 --frames 8 --timeout 20 --json " + json.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("lights 100/648"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(test::readFile(json));
  ASSERT_EQ(j["frames"].size(), 8u);
  double first = -1.0;
  for (const auto& f : j["frames"]) {
    ASSERT_EQ(f["lights"].size(), 100u);
    double y = 0.0;
    for (const auto& l : f["lights"]) {
      y += 0.2126 * l["rgb"][0].get<double>() + 0.7152 * l["rgb"][1].get<double>() +
           0.0722 * l["rgb"][2].get<double>();
    }
    if (first < 0.0) first = y;
    EXPECT_NEAR(y, first, 0.02 * first);  // a steady scene: the prefix carries the power
  }
  EXPECT_EQ(server.process.stop(), 0);
}

// The budget's contract (issue 23): counts are refused with the rule before anything is
// subscribed (one line, exit 1); --level takes exactly the level asked for and a level the
// stream lacks is refused naming the levels it has, never quietly its top level; --print-stats
// is the flag's name (--stats still works, warning once); the closing byte rate is the mean
// over the run and says so.
TEST(StreamCli, ListenBudgetContract) {
  const std::string nobody = "tcp://127.0.0.1:" + std::to_string(test::freeTcpPort());
  const std::pair<const char*, const char*> refused[] = {
      {"--lights -5", "--lights -5: N must be >= 1 (omit --lights for all the lights)"},
      {"--lights 0", "--lights 0: N must be >= 1"},
      {"--layers -3", "--layers -3: K must be in 0.."},
      {"--level -1", "--level -1: K must be in 0.."},
      {"--rate -10", "--rate -10: bytes/s must be a finite number >= 0"},
      {"--level 2 --weights equal", "--level takes a cell-weighted level"},
  };
  for (const auto& [args, says] : refused) {
    SCOPED_TRACE(args);
    const auto r = run("lightstream-server listen --connect " + nobody + " --timeout 1 " + args);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(test::lineCount(r.err), 1) << r.err;
    EXPECT_EQ(r.err.rfind("lightstream-server: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << r.err;
  }

  Bound server(serveArgs(), test::tempDir() / "serve-budget.log", kServing);
  ASSERT_FALSE(server.endpoint.empty());
  const std::string listen = "lightstream-server listen --connect " + server.endpoint;
  // 648 lights: levels 8, 24, 72, 216, 648 (0..4)
  const auto nine = run(listen + " --level 9 --frames 2 --timeout 20");
  EXPECT_EQ(nine.status, 1) << nine.err;
  EXPECT_NE(nine.err.find("lightstream-server: " + server.endpoint +
                          ": level 9 asked for, but the stream has levels 0..4\n"),
            std::string::npos)
      << nine.err;
  EXPECT_EQ(nine.out.find("seq "), std::string::npos) << nine.out;  // no frame of another level
  const auto four = run(listen + " --level 4 --frames 2 --timeout 20 --print-stats");
  ASSERT_EQ(four.status, 0) << four.err;
  EXPECT_NE(four.out.find("lights 648/648  level 4"), std::string::npos) << four.out;
  EXPECT_NE(four.err.find("bytes/s mean over the run ("), std::string::npos) << four.err;
  EXPECT_EQ(four.err.find("--print-stats"), std::string::npos) << four.err;
  const auto old = run(listen + " --frames 2 --timeout 20 --stats");
  ASSERT_EQ(old.status, 0) << old.err;
  EXPECT_NE(old.err.find("warning: listen --stats is deprecated, use --print-stats"),
            std::string::npos)
      << old.err;
  EXPECT_EQ(server.process.stop(), 0);
}

TEST(StreamCli, FewerLayersMeanFewerBytes) {
  Bound server(serveArgs(), test::tempDir() / "serve2.log", kServing);
  ASSERT_FALSE(server.endpoint.empty());
  auto bytesFor = [&](const std::string& layers) {
    const auto r = run("lightstream-server listen --connect " + server.endpoint + " --layers " +
                       layers + " --frames 6 --timeout 20");
    EXPECT_EQ(r.status, 0) << r.err;
    const auto at = r.out.rfind("bytes ");
    return at == std::string::npos ? 0.0 : std::stod(r.out.substr(at + 6));
  };
  const double small = bytesFor("0"), large = bytesFor("4");
  EXPECT_GT(small, 0.0);
  // Layer 0 has 8 lights, layers 0..4 have 648: the bytes follow.
  EXPECT_GT(large, 10.0 * small) << small << " vs " << large;
}

TEST(StreamCli, CurveAdmitsOnlyListedClients) {
  const fs::path d = test::tempDir();
  for (const char* k : {"server", "client", "stranger"}) {
    ASSERT_EQ(run("lightstream-server keygen " + (d / k).string()).status, 0);
  }
  Bound server(serveArgs("--curve-key " + (d / "server.key").string() + " --allow " +
                         (d / "client.pub").string()),
               d / "serve3.log", kServing);
  ASSERT_FALSE(server.endpoint.empty());
  const std::string base = "lightstream-server listen --connect " + server.endpoint +
                           " --frames 3 --server-key " + (d / "server.pub").string();
  const auto ok = run(base + " --timeout 20 --client-key " + (d / "client.key").string());
  EXPECT_EQ(ok.status, 0) << ok.err;
  const auto refused = run(base + " --timeout 3 --client-key " + (d / "stranger.key").string());
  EXPECT_NE(refused.status, 0);
  EXPECT_NE(refused.err.find("no frame within"), std::string::npos) << refused.err;
  const auto plain = run("lightstream-server listen --connect " + server.endpoint +
                         " --frames 1 --timeout 3");
  EXPECT_NE(plain.status, 0);
}

TEST(StreamCli, RelayForwards) {
  Bound server(serveArgs(), test::tempDir() / "serve4.log", kServing);
  ASSERT_FALSE(server.endpoint.empty());
  Bound relay("lightstream-server relay --connect " + server.endpoint + " --bind " + kAnyPort,
              test::tempDir() / "relay.log", kRelaying);
  ASSERT_FALSE(relay.endpoint.empty());
  const auto r = run("lightstream-server listen --connect " + relay.endpoint +
                     " --lights 24 --frames 4 --timeout 20");
  EXPECT_EQ(r.status, 0) << r.err;
  // The default: the largest cell level within 24 lights (level 1 of 8/24/72/216/648).
  EXPECT_NE(r.out.find("lights 24/24  level 1"), std::string::npos) << r.out;
  EXPECT_EQ(relay.process.stop(), 0);
}

TEST(StreamCli, NoServerIsAClearError) {
  // A port nobody listens on (picked by the kernel, not from the pid).
  const int port = test::freeTcpPort();
  ASSERT_GT(port, 0);
  const auto r = run("lightstream-server listen --connect tcp://127.0.0.1:" +
                     std::to_string(port) + " --timeout 1");
  EXPECT_NE(r.status, 0);
  EXPECT_EQ(test::lineCount(r.err), 1) << r.err;
  const auto bad = run(std::string("lightstream-server serve --source synth:/no/map.exr --bind ") + kAnyPort);
  EXPECT_NE(bad.status, 0);
  EXPECT_EQ(test::lineCount(bad.err), 1) << bad.err;
}

}  // namespace
}  // namespace ls

namespace ls {
namespace {

// An independent subscriber (Python, protobuf code generated from proto/, its own octahedral
// decoding) receives the same frames as `listen`: same sequence numbers, light counts, layer
// boundaries, directions, and Sum rgb equal to the frames' total power.
TEST(StreamCli, IndependentPythonSubscriberAgrees) {
  Bound server(serveArgs("", 216), test::tempDir() / "serve6.log", kServing);
  ASSERT_FALSE(server.endpoint.empty());
  const fs::path pyOut = test::tempDir() / "python.json";
  const fs::path cppOut = test::tempDir() / "cpp.json";
  const std::string py = std::string("/usr/bin/python3 ") + LS_SOURCE_DIR +
                         "/tests/python/subscriber.py " + LS_PY_PROTO_DIR + " " + server.endpoint +
                         " default 60 " + pyOut.string() + " 30";
  std::thread python([&] { EXPECT_EQ(std::system(py.c_str()), 0) << py; });
  // The server is already streaming (its endpoint is read from its log), so the two
  // subscribers start at different frames, either first: each takes 60 frames (2 s at 30 fps),
  // windows that overlap unless one starts 1.8 s after the other.
  // The Python subscriber reads the equal layers; listen takes them too to compare.
  const auto r = run("lightstream-server listen --connect " + server.endpoint +
                     " --weights equal --frames 60 --timeout 30 --quiet --json " + cppOut.string());
  python.join();
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json p = nlohmann::json::parse(test::readFile(pyOut));
  const nlohmann::json c = nlohmann::json::parse(test::readFile(cppOut));
  std::size_t compared = 0;
  for (const auto& pf : p["frames"]) {
    for (const auto& cf : c["frames"]) {
      if (cf["index"] != pf["sequence"]) continue;
      ++compared;
      ASSERT_EQ(pf["light_count"].get<std::size_t>(), 216u);
      ASSERT_EQ(cf["lights"].size(), 216u);
      double sum[3] = {0, 0, 0};
      for (std::size_t i = 0; i < 216; ++i) {
        for (int k = 0; k < 3; ++k) {
          EXPECT_NEAR(cf["lights"][i]["direction"][k].get<double>(),
                      pf["directions"][i][k].get<double>(), 1e-6);
          sum[k] += cf["lights"][i]["rgb"][k].get<double>();
        }
      }
      for (int k = 0; k < 3; ++k) {
        const double total = pf["total_rgb"][k].get<double>();
        EXPECT_NEAR(sum[k], total, 1e-4 * total + 1e-9);
      }
      EXPECT_EQ(pf["boundaries"].back().get<std::size_t>(), 216u);
    }
  }
  EXPECT_GE(compared, 6u) << "frames both subscribers saw";
}

}  // namespace
}  // namespace ls

namespace ls {
namespace {

// serve reads its options from a CLI11 config file as well as from flags.
TEST(StreamCli, ServeTakesAConfigFile) {
  const fs::path& d = recording();
  const fs::path config = test::tempDir() / "serve.ini";
  {
    std::FILE* f = std::fopen(config.c_str(), "w");
    std::fprintf(f, "[serve]\nsource = \"files:%s\"\nlens = \"%s\"\nresponse = \"%s\"\nloop = true\n"
                    "bind = \"%s\"\nlights = 72\nstream = \"cfg\"\n",
                 (d / "frame_*.png").c_str(), (d / "lens.yaml").c_str(),
                 (d / "response.yaml").c_str(), "tcp://127.0.0.1:*");
    std::fclose(f);
  }
  Bound server("lightstream-server serve --config " + config.string(),
               test::tempDir() / "serve7.log", kServing);
  ASSERT_FALSE(server.endpoint.empty());
  const auto r = run("lightstream-server listen --connect " + server.endpoint +
                     " --stream cfg --frames 3 --timeout 20");
  EXPECT_EQ(r.status, 0) << r.err << test::readFile(test::tempDir() / "serve7.log");
  EXPECT_NE(r.out.find("lights 72/72"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace ls
