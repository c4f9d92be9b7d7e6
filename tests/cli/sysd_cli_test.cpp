// serve, relay and record as systemd Type=notify services (deploy/systemd): under a fake service
// manager (NOTIFY_SOCKET, WATCHDOG_USEC) each says READY=1 once it works, keeps the watchdog fed
// from its loop, and says STOPPING=1 on SIGTERM before it exits 0.
#include <chrono>
#include <csignal>
#include <filesystem>
#include <regex>
#include <string>
#include <system_error>
#include <thread>

#include <gtest/gtest.h>

#include "cli/cli_util.h"
#include "sysd/fake_manager.h"

namespace ls {
namespace {

namespace fs = std::filesystem;

#ifdef LS_HAVE_LIBSYSTEMD_TEST
constexpr bool kHaveLibsystemd = true;
#else
constexpr bool kHaveLibsystemd = false;
#endif

// The environment systemd gives a Type=notify service with WatchdogSec=0.4 (keep-alives every
// 0.2 s at the latest).
std::string notifyEnv(const test::FakeManager& m) {
  return "NOTIFY_SOCKET=" + m.path() + " WATCHDOG_USEC=400000; export NOTIFY_SOCKET WATCHDOG_USEC; ";
}

std::string synthSource() {
  return "--source synth:" + std::string(LS_DATA_DIR) + "/hdri/park.exr --lights 72";
}

// READY, then at least three keep-alives, then STOPPING after SIGTERM and a clean exit.
void expectServiceLifecycle(test::FakeManager& m, test::Background& proc, const char* what) {
  std::string seen;
  ASSERT_TRUE(m.waitFor("READY=1", 30.0, &seen)) << what << ": no READY=1; got:\n"
                                                  << seen << "log:\n" << proc.log();
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(m.waitFor("WATCHDOG=1", 5.0, &seen)) << what << ": keep-alive " << i
                                                     << " missing; got:\n" << seen;
  }
  EXPECT_EQ(proc.stop(SIGTERM), 0) << proc.log();
  EXPECT_TRUE(m.waitFor("STOPPING=1", 1.0, &seen)) << what << ": no STOPPING=1; got:\n" << seen;
  EXPECT_NE(proc.log().find("systemd: notifying"), std::string::npos) << proc.log();
}

TEST(SysdCli, ServeRelayAndRecordNotifyTheServiceManager) {
  if (!kHaveLibsystemd) GTEST_SKIP() << "built without libsystemd";
  const fs::path dir = test::tempDir() / "sysd";
  fs::create_directories(dir);
  test::FakeManager serveManager(false), relayManager(false), recordManager(false);
  ASSERT_TRUE(serveManager.bound() && relayManager.bound() && recordManager.bound());

  test::Background serve("lightstream-server serve " + synthSource() +
                             " --bind tcp://127.0.0.1:* --fps 20",
                         dir / "serve.log", notifyEnv(serveManager));
  const auto up = test::waitForEndpoint(dir / "serve.log", "serving .* on (tcp://[0-9.:]+)");
  ASSERT_TRUE(up) << serve.log();
  // READY comes after the first frame went out, with what it serves as the status.
  std::string seen;
  ASSERT_TRUE(serveManager.waitFor("READY=1", 30.0, &seen)) << seen << serve.log();
  EXPECT_NE(seen.find("STATUS=serving synth"), std::string::npos) << seen;

  test::Background relay("lightstream-server relay --connect " + *up + " --bind tcp://127.0.0.1:*",
                         dir / "relay.log", notifyEnv(relayManager));
  const auto down = test::waitForEndpoint(dir / "relay.log", "relaying .* -> (tcp://[0-9.:]+)");
  ASSERT_TRUE(down) << relay.log();

  // The recorder takes the server itself: through the relay it often got nothing within 10 s
  // here (main's binary too: "relay stopped by signal: 0 messages"), which an empty take
  // exiting 0 used to hide; a record that gets nothing now exits 1 (issue 23).
  test::Background record("lightstream-server record --connect " + *up + " -o " +
                              (dir / "take.mcap").string(),
                          dir / "record.log", notifyEnv(recordManager));
  // Recording for real (its first chunk is on disk) before the stop: a record that got nothing
  // exits 1 and removes its empty file (issue 23).
  // 30 s: on a loaded box (load 7 on 2 cores) a first chunk took over 10 s (main's binary too).
  for (int k = 0; k < 1500; ++k) {
    std::error_code ec;
    if (fs::exists(dir / "take.mcap", ec) && fs::file_size(dir / "take.mcap", ec) > 1000) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  expectServiceLifecycle(recordManager, record, "record");
  EXPECT_TRUE(fs::exists(dir / "take.mcap"));
  expectServiceLifecycle(relayManager, relay, "relay");
  // The serve's status line follows its stats (once a second).
  EXPECT_TRUE(serveManager.waitFor("fps,", 5.0, &seen)) << seen;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(serveManager.waitFor("WATCHDOG=1", 5.0, &seen)) << seen;
  EXPECT_EQ(serve.stop(SIGTERM), 0) << serve.log();
  EXPECT_TRUE(serveManager.waitFor("STOPPING=1", 1.0, &seen)) << seen;
}

TEST(SysdCli, TheRenderClientNotifiesTheServiceManager) {
  if (!kHaveLibsystemd) GTEST_SKIP() << "built without libsystemd";
  if (!fs::exists(fs::path(LS_BIN_DIR) / "lightstream-client")) {
    GTEST_SKIP() << "no lightstream-client in this build";
  }
  const fs::path dir = test::tempDir() / "sysd-client";
  fs::create_directories(dir);
  test::FakeManager manager(false);
  ASSERT_TRUE(manager.bound());
  test::Background serve("lightstream-server serve " + synthSource() +
                             " --bind tcp://127.0.0.1:* --fps 10",
                         dir / "serve.log");
  const auto up = test::waitForEndpoint(dir / "serve.log", "serving .* on (tcp://[0-9.:]+)");
  ASSERT_TRUE(up) << serve.log();
  // READY once the first frame is shown, with the stream as its status.
  test::Background client("lightstream-client --connect " + *up +
                              " --headless --lights 24 --shadows 2 --width 64 --height 48",
                          dir / "client.log", notifyEnv(manager));
  std::string seen;
  ASSERT_TRUE(manager.waitFor("READY=1", 60.0, &seen)) << seen << client.log();
  EXPECT_NE(seen.find("STATUS=rendering " + *up), std::string::npos) << seen;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(manager.waitFor("WATCHDOG=1", 5.0, &seen)) << "keep-alive " << i << ":\n" << seen;
  }
  EXPECT_EQ(client.stop(SIGTERM), 0) << client.log();
  EXPECT_TRUE(manager.waitFor("STOPPING=1", 1.0, &seen)) << seen;
  EXPECT_NE(client.log().find("systemd: notifying"), std::string::npos) << client.log();
  EXPECT_EQ(serve.stop(SIGTERM), 0) << serve.log();
}

TEST(SysdCli, WithoutAManagerNothingIsSaid) {
  // Outside systemd the commands run as before and do not mention it.
  const fs::path dir = test::tempDir() / "sysd-none";
  fs::create_directories(dir);
  test::Background serve("lightstream-server serve " + synthSource() +
                             " --bind tcp://127.0.0.1:* --frames 2",
                         dir / "serve.log", "unset NOTIFY_SOCKET; ");
  EXPECT_EQ(serve.wait(30.0), 0) << serve.log();
  EXPECT_EQ(serve.log().find("systemd"), std::string::npos) << serve.log();
}

}  // namespace
}  // namespace ls
