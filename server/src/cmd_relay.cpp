// lightstream-server relay and keygen: studio fan-out and CURVE keys.
#include <atomic>
#include <chrono>
#include <csignal>
#include <memory>
#include <string>
#include <thread>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/net/curve.h"
#include "ls/net/relay.h"

namespace ls::cli {
namespace {

std::atomic<bool> gRelayStop{false};
extern "C" void onRelaySignal(int) { gRelayStop.store(true); }

struct RelayCliOptions {
  std::string connect, bind;
  double seconds = 0.0;  // 0: until SIGINT / SIGTERM
};

void runRelay(const RelayCliOptions& o) {
  net::Context context;  // outlives the relay (declared before it)
  Result<std::unique_ptr<net::Relay>> relay = net::Relay::start(context, o.connect, o.bind, {});
  if (!relay) throw UserError(relay.error());
  spdlog::info("relaying {} -> {}", o.connect, relay.value()->endpoint());
  gRelayStop.store(false);
  std::signal(SIGINT, onRelaySignal);
  std::signal(SIGTERM, onRelaySignal);
  const auto start = std::chrono::steady_clock::now();
  while (!gRelayStop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (o.seconds > 0.0 &&
        std::chrono::steady_clock::now() - start > std::chrono::duration<double>(o.seconds)) {
      break;
    }
  }
  relay.value()->stop();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  const net::RelayStats s = relay.value()->stats();
  spdlog::info("relay stopped: {} messages, {} bytes forwarded", s.messagesDown, s.bytesDown);
}

}  // namespace

void addRelayCommand(CLI::App& app) {
  auto o = std::make_shared<RelayCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "relay", "Forward a light stream (XSUB/XPUB): subscriptions travel upstream");
  cmd->add_option("--connect", o->connect, "Upstream server or relay")->required();
  cmd->add_option("--bind", o->bind, "Endpoint for downstream nodes")->required();
  cmd->add_option("--seconds", o->seconds, "Stop after this long (0: until SIGINT)")
      ->capture_default_str();
  cmd->callback([o] { runRelay(*o); });

  auto base = std::make_shared<std::string>();
  CLI::App* keygen = app.add_subcommand(
      "keygen", "Make a CURVE key pair: BASE.key (secret, mode 0600) and BASE.pub (public)");
  keygen->add_option("base", *base, "Path without extension")->required();
  keygen->callback([base] {
    Result<net::KeyPair> k = net::keygen(*base);
    if (!k) throw UserError(k.error());
    std::printf("%s\n", k->publicKey.c_str());
    spdlog::info("wrote {0}.key and {0}.pub", *base);
  });
}

}  // namespace ls::cli
