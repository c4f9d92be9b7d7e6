// The command-line contract (docs/usage.md, "The contract"), for every command of
// lightstream-server: bad input -> one line "lightstream-server: what and why" on stderr and exit
// status 1; --help -> exit 0; numbers range-checked before use; unknown config keys refused by
// name; renamed options still work, with a warning.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/cli_util.h"

namespace ls {
namespace {

namespace fs = std::filesystem;

// stderr without the deprecation warnings: the lines the contract is about.
std::vector<std::string> errorLines(const std::string& err) {
  std::vector<std::string> lines;
  std::size_t at = 0;
  while (at < err.size()) {
    std::size_t end = err.find('\n', at);
    if (end == std::string::npos) end = err.size();
    std::string line = err.substr(at, end - at);
    if (!line.empty() && line.find(": warning: ") == std::string::npos) lines.push_back(line);
    at = end + 1;
  }
  return lines;
}

struct BadInput {
  std::string args;      ///< after "lightstream-server "
  std::string expected;  ///< a part of the one line
};

std::string park() { return std::string(LS_DATA_DIR) + "/hdri/park.exr"; }

std::vector<BadInput> badInputs() {
  const std::string p = park();
  return {
      {"", "a command is required"},
      {"nosuch", "unknown command 'nosuch'"},
      {"sample --lights abc " + p, "--lights"},
      {"sample --lights -5 " + p, "--lights"},
      {"sample --method nosuch " + p, "nosuch"},
      {"sample /nonexistent/map.exr", "/nonexistent/map.exr"},
      {"bench --nosuch", "--nosuch"},
      {"score", "required"},
      {"synth", "required"},
      {"serve --source synth:" + p + " --bind tcp://127.0.0.1:99999", "99999"},
      {"serve --source synth:" + p + " --bind tcp://nonsense", "no port"},
      {"serve --source synth:" + p + " --fps -3", "--fps"},
      {"serve --source synth:" + p + " --lights 0", "--lights"},
      {"serve --source synth:" + p + " --frames -1", "--frames"},
      {"listen", "--connect is required"},
      {"listen --connect tcp://127.0.0.1:0 --frames 1", "port '0'"},
      {"listen --connect tcp://127.0.0.1:5555 --frames -2", "--frames"},
      {"relay --connect tcp://127.0.0.1:1 --duration -1", "--duration"},
      {"relay --connect nonsense", "nonsense"},
      {"keygen", "required"},
      {"record --connect tcp://127.0.0.1:5555", "--out is required"},
      {"play /nonexistent.mcap", "/nonexistent.mcap"},
      {"inspect /nonexistent.mcap", "/nonexistent.mcap"},
      {"export /nonexistent.mcap --json -", "/nonexistent.mcap"},
      {"recover /nonexistent.mcap --out /tmp/x.mcap", "/nonexistent.mcap"},
      {"calibrate", "a command is required"},
      {"calibrate fisheye", "required"},
      {"calibrate equidistant", "required"},
      {"calibrate photometric", "required"},
      {"calibrate merge", "required"},
  };
}

// One case per row (each a few hundred ms), so that a loaded machine never runs into the
// timeout of one long test.
class BadInputCase : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputCase, IsOneLineAndExitOne) {
  const BadInput& b = GetParam();
  const test::RunResult r = test::run("lightstream-server " + b.args + " < /dev/null");
  SCOPED_TRACE("lightstream-server " + b.args);
  EXPECT_EQ(r.status, 1) << r.err;
  const std::vector<std::string> lines = errorLines(r.err);
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_EQ(lines[0].rfind("lightstream-server: ", 0), 0u) << lines[0];
  EXPECT_NE(lines[0].find(b.expected), std::string::npos) << lines[0];
}

INSTANTIATE_TEST_SUITE_P(ContractCli, BadInputCase, ::testing::ValuesIn(badInputs()),
                         [](const ::testing::TestParamInfo<BadInput>& row) {
                           return "Row" + std::to_string(row.index);
                         });

TEST(ContractCli, HelpOfEveryCommandExitsZero) {
  for (const char* c : {"", "sample", "bench", "score", "synth", "serve", "listen", "relay",
                        "keygen", "record", "play", "inspect", "export", "recover", "calibrate",
                        "calibrate fisheye", "calibrate equidistant", "calibrate photometric",
                        "calibrate merge"}) {
    const test::RunResult r = test::run("lightstream-server " + std::string(c) + " --help");
    SCOPED_TRACE(c);
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("Usage:"), std::string::npos);
    EXPECT_TRUE(r.err.empty()) << r.err;
  }
}

TEST(ContractCli, AnUnknownConfigKeyIsRefusedByName) {
  const fs::path config = test::tempDir() / "typo.toml";
  std::ofstream(config) << "[serve]\nlihgts = 72\n";
  const test::RunResult r = test::run("lightstream-server serve --source synth:" + park() +
                                      " --frames 1 --config " + config.string());
  EXPECT_EQ(r.status, 1);
  const std::vector<std::string> lines = errorLines(r.err);
  ASSERT_EQ(lines.size(), 1u) << r.err;
  EXPECT_NE(lines[0].find("lihgts"), std::string::npos) << lines[0];
  // The right key is taken.
  std::ofstream(config) << "[serve]\nlights = 72\nframes = 1\nbind = \"tcp://127.0.0.1:*\"\n";
  const test::RunResult ok =
      test::run("lightstream-server serve --source synth:" + park() + " --config " + config.string());
  EXPECT_EQ(ok.status, 0) << ok.err;
}

TEST(ContractCli, LocalhostIsAcceptedWhereverAnEndpointIs) {
  const int port = test::freeTcpPort();
  ASSERT_GT(port, 0);
  test::Background serve("lightstream-server serve --source synth:" + park() +
                         " --fps 20 --lights 8 --frames 400 --bind tcp://localhost:" +
                         std::to_string(port),
                         test::tempDir() / "serve-localhost.log");
  // Serving (a loaded machine can take seconds to open the synthetic camera).
  ASSERT_TRUE(test::waitForEndpoint(test::tempDir() / "serve-localhost.log", "serving .* on (tcp://[^ ]+)"))
      << test::readFile(test::tempDir() / "serve-localhost.log");
  const test::RunResult listen = test::run("lightstream-server listen --connect tcp://localhost:" +
                                           std::to_string(port) + " --frames 3 --timeout 10 -q");
  EXPECT_EQ(listen.status, 0) << listen.err;
  EXPECT_NE((listen.out + listen.err).find("3 frames"), std::string::npos) << listen.out << listen.err;
}

TEST(ContractCli, RenamedOptionsWorkAndWarn) {
  const test::RunResult r =
      test::run("lightstream-server relay --connect tcp://127.0.0.1:1 --bind tcp://127.0.0.1:* "
                "--seconds 0.1");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("--seconds is deprecated, use --duration"), std::string::npos) << r.err;
}

TEST(ContractCli, KeygenDoesNotReplaceAPairWithoutForce) {
  const std::string base = (test::tempDir() / "node").string();
  ASSERT_EQ(test::run("lightstream-server keygen " + base).status, 0);
  const std::string pub = test::readFile(base + ".pub");
  const test::RunResult again = test::run("lightstream-server keygen " + base);
  EXPECT_EQ(again.status, 1);
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
  EXPECT_EQ(test::readFile(base + ".pub"), pub);
  EXPECT_EQ(test::run("lightstream-server keygen --force " + base).status, 0);
  EXPECT_NE(test::readFile(base + ".pub"), pub);
}

}  // namespace
}  // namespace ls
