// lightstream-server relay and keygen: studio fan-out and CURVE keys.
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/cli/options.h"
#include "net_cli.h"
#include "ls/net/curve.h"
#include "ls/net/relay.h"
#include "ls/sysd/notifier.h"

namespace ls::cli {
namespace {


struct RelayCliOptions {
  std::string connect;
  SecureBindOptions secure{.bind = "tcp://127.0.0.1:5556"};  // downstream, loopback by default
  double durationS = 0.0;  // 0: until SIGINT / SIGTERM
  std::string clientKey, serverKey;  // upstream: this relay's client key, the server's .pub
};

void runRelay(const RelayCliOptions& o) {
  // SIGINT / SIGTERM at any moment end the relay with a log line and exit 0 (main installs the
  // handler before start-up).
  std::atomic<bool>& gRelayStop = stopRequested();
  net::RelayOptions ro;
  ro.downstreamCurve = o.secure.curve();
  ro.upstreamCurve = clientCurve(o.clientKey, o.serverKey);
  net::Context context;  // outlives the relay (declared before it)
  Result<std::unique_ptr<net::Relay>> relay = net::Relay::start(context, o.connect, o.secure.bind, ro);
  if (!relay) throw UserError(relay.error());
  logFdLimit("relay");
  spdlog::info("relaying {} -> {} (upstream {}, downstream {})", o.connect,
               relay.value()->endpoint(), ro.upstreamCurve ? "CURVE" : "no security",
               ro.downstreamCurve ? "CURVE" : "no security");
  NetWatch watch("relay");
  // systemd (deploy/systemd): READY once bound, WATCHDOG from this loop, STOPPING at the end.
  sysd::Notifier sd;
  if (sd.enabled() || sd.unsupported()) spdlog::info("{}", sd.describe());
  sd.notifyReady("relaying " + o.connect + " -> " + relay.value()->endpoint());
  const auto start = std::chrono::steady_clock::now();
  while (!gRelayStop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!relay.value()->running()) {
      // The forwarding thread ended on its own (a socket failed): a relay that forwards nothing
      // must not look alive to systemd or to its nodes.
      sd.notifyStopping();
      throw UserError(relay.value()->endStatus().error());
    }
    watch.check(relay.value()->stats().authRefused);
    sd.notifyWatchdog();
    if (o.durationS > 0.0 &&
        std::chrono::steady_clock::now() - start > std::chrono::duration<double>(o.durationS)) {
      break;
    }
  }
  sd.notifyStopping();
  relay.value()->stop();
  const net::RelayStats s = relay.value()->stats();
  spdlog::info("relay stopped{}: {} messages, {} bytes forwarded, {} subscriptions up ({} "
               "refused), {} CURVE clients admitted, {} refused",
               gRelayStop.load() ? " by signal" : "", s.messagesDown, s.bytesDown,
               s.subscriptionsUp, s.subscriptionsRefused, s.authAdmitted, s.authRefused);
}

}  // namespace

void addRelayCommand(CLI::App& app) {
  auto o = std::make_shared<RelayCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "relay", "Forward a light stream (XSUB/XPUB): subscriptions travel upstream");
  cmd->add_option("--connect", o->connect, "Upstream server or relay")->required();
  addSecureBindOptions(*cmd, o->secure, "downstream nodes");
  cmd->add_option("--client-key", o->clientKey,
                  "CURVE upstream: this relay's client key file (keygen .key)");
  cmd->add_option("--server-key", o->serverKey,
                  "CURVE upstream: the upstream server's public key file (.pub)");
  cmd->add_option("--duration", o->durationS, "Stop after this many seconds (0: until SIGINT)")
      ->capture_default_str()
      ->check(inRange(0, 1e9));
  cmd->callback([o] { runRelay(*o); });

  struct KeygenOptions {
    std::string base;
    bool force = false;
  };
  auto k = std::make_shared<KeygenOptions>();
  CLI::App* keygen = app.add_subcommand(
      "keygen", "Make a CURVE key pair: BASE.key (secret, mode 0600) and BASE.pub (public)");
  keygen->add_option("base", k->base, "Path without extension")->required();
  keygen->add_flag("--force", k->force,
                   "Replace an existing pair (every node pinned to the old public key must then "
                   "be given the new one)");
  keygen->callback([k] {
    if (!k->force) {
      for (const char* ext : {".key", ".pub"}) {
        std::error_code ec;
        if (std::filesystem::exists(k->base + ext, ec))
          throw UserError(k->base + ext + " exists: not replacing a key pair that nodes may be "
                          "pinned to (give --force to replace it)");
      }
    }
    Result<net::KeyPair> kp = net::keygen(k->base);
    if (!kp) throw UserError(kp.error());
    std::printf("%s\n", kp->publicKey.c_str());
    spdlog::info("wrote {0}.key and {0}.pub", k->base);
  });
}

}  // namespace ls::cli
