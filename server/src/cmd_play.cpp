// `play`: a take published again as a live server does (ls_record's Player, paced by the
// Pacer StreamServer uses), secure like serve: loopback by default, CURVE, --insecure.
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "cmd_record.h"
#include "net_cli.h"
#include "ls/net/context.h"
#include "ls/net/publisher.h"
#include "ls/record/player.h"

namespace ls::cli {
namespace {

struct PlayOptions {
  std::string path;
  SecureBindOptions secure{.bind = "tcp://127.0.0.1:5555"};
  std::string speed = "1";
  record::PlayerOptions player;
  double waitSubscriberS = 0.0;
};

// The old --rate (a speed factor) is rewritten to --speed, with a warning, by main's ls_cli
// CommandLine (Renamed).
void runPlay(PlayOptions& o) {
  Result<double> speed = record::parseSpeed(o.speed);
  if (!speed) failWith(speed.status());
  o.player.speed = speed.value();
  net::PublisherOptions po;
  po.curve = o.secure.curve();
  Result<std::unique_ptr<record::Player>> player = record::Player::open(o.path, o.player);
  if (!player) failWith(player.status());
  record::Player& p = *player.value();
  po.stream = p.stream();
  po.sendHighWaterMark = 1'000'000;  // a replay at full speed does not drop at a recorder
  net::Context context;  // outlives the publisher (declared before it)
  Result<std::unique_ptr<net::Publisher>> bound = net::Publisher::bind(context, o.secure.bind, po);
  if (!bound) throw UserError(bound.error());
  net::Publisher& pub = *bound.value();
  spdlog::info("playing {} (stream '{}') on {} at speed {}{}{}", o.path, p.stream(),
               pub.endpoint(), o.speed, o.player.loop ? ", looping" : "",
               po.curve ? ", CURVE" : "");
  const std::atomic<bool>& stop = stopRequested();
  using Clock = std::chrono::steady_clock;
  if (o.waitSubscriberS > 0.0) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(o.waitSubscriberS));
    while (!stop.load() && pub.stats().subscriptions == 0 && Clock::now() < until) {
      pub.pump(std::chrono::milliseconds(20));
    }
    pub.pump(std::chrono::milliseconds(50));
  }
  Result<record::PlayReport> r =
      p.play(pub, [&pub](std::chrono::milliseconds wait) { pub.pump(wait); }, stop);
  // The publisher does not linger: give the last messages time to leave.
  for (int i = 0; i < 10 && !stop.load(); ++i) pub.pump(std::chrono::milliseconds(50));
  if (!r) failWith(r.status());
  const std::string jitter = r->paced ? fmt::format(", lateness p50 {:.0f} us p99 {:.0f} us",
                                                    r->latenessP50Us, r->latenessP99Us)
                                      : "";
  spdlog::info("played {} messages in {} pass{}{}; {} dropped", r->published, r->passes,
               r->passes == 1 ? "" : "es", jitter, pub.stats().dropped);
}

}  // namespace

void addPlayCommand(CLI::App& app) {
  auto o = std::make_shared<PlayOptions>();
  CLI::App* cmd = app.add_subcommand(
      "play", "Publish a recorded take again with its original timing, as a live server does");
  cmd->add_option("take", o->path, "MCAP file")->required();
  addSecureBindOptions(*cmd, o->secure, "clients");
  cmd->add_option("--speed", o->speed, "Replay speed factor: 1, 2, 0.5, ... or max")
      ->capture_default_str();
  cmd->add_flag("--loop", o->player.loop, "Start again at the end (clients see a new segment)");
  cmd->add_option("--start", o->player.startS,
                  "Start this many seconds into the take (past its end: exit 1)");
  cmd->add_option("--end", o->player.endS, "Stop this many seconds into the take");
  cmd->add_option("--wait-subscriber", o->waitSubscriberS,
                  "Wait up to this many seconds for a first subscriber before playing");
  cmd->add_option("--max-gap", o->player.maxGapS,
                  "Play a longer pause of the take as this many seconds")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  cmd->callback([o] { runPlay(*o); });
}

}  // namespace ls::cli
