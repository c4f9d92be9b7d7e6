// lightstream-server listen: the smallest render-node client. Subscribes to the layers that a
// light budget needs, assembles each frame, prints it, and can write the received lights.
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/cli/options.h"
#include "ls/cli/budget_options.h"
#include "net_cli.h"
#include "ls/lightjson/light_json.h"
#include "ls/net/curve.h"
#include "ls/net/stream_client.h"
#include "ls/wire/budget_request.h"
#include "ls/wire/frame.h"
#include "ls/wire/stream_writer.h"

namespace ls::cli {
namespace {


struct ListenOptions {
  std::string connect;
  std::string stream = "default";
  wire::BudgetRequest budget;  // --lights --layers --level --rate --target-error --weights
  std::uint64_t frames = 0;  // 0: until SIGINT or silence
  double timeoutS = 10.0;    // give up after this long without a frame
  std::string jsonPath;
  bool printStats = false;   // print every Stats message
  std::string clientKey, serverKey;  // CURVE
  bool quiet = false;
};

// Why no frame came, from what the receiver saw: its rejections, or nothing at all.
std::string noFrameReason(const net::StreamClient& client, const std::string& stream) {
  const wire::ReceiverStats& rs = client.receiver().stats();
  if (rs.rejectedTotal() > 0) return "every message was refused: " + rs.describeRejections();
  if (client.subscriber().malformed() > 0)
    return std::to_string(client.subscriber().malformed()) + " malformed ZeroMQ messages";
  if (rs.messages == 0)
    return "nothing arrived (is the server running, its CURVE key and allowlist right, the "
           "stream id '" + stream + "'?)";
  return std::to_string(rs.messages) + " messages but no complete frame";
}

void runListen(ListenOptions& o) {
  // SIGINT / SIGTERM at any moment end the loop, write what was received and exit 0 (main
  // installs the handler before start-up; the flag is checked before the first frame).
  std::atomic<bool>& gListenStop = stopRequested();
  Result<wire::ReceiverBudget> budget = wire::budgetFromRequest(o.budget);
  if (!budget) throw UserError(budget.error());
  if (!(o.timeoutS > 0.0) || !std::isfinite(o.timeoutS))
    throw UserError("--timeout must be a finite number of seconds > 0");
  net::StreamClientOptions co;
  co.stream = o.stream;
  co.budget = budget.value();
  co.subscriber.curve = clientCurve(o.clientKey, o.serverKey);
  net::Context context;  // outlives the client (declared before it)
  Result<std::unique_ptr<net::StreamClient>> connected =
      net::StreamClient::connect(context, o.connect, co);
  if (!connected) throw UserError(connected.error());
  net::StreamClient& client = *connected.value();

  using Clock = std::chrono::steady_clock;
  const auto timeout =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.timeoutS));
  const auto start = Clock::now();
  auto lastFrameAt = start;
  bool announced = false, silent = false;
  std::uint64_t frames = 0;
  // --json is written as frames arrive (memory stays flat; a signal loses nothing).
  std::unique_ptr<SequenceJsonWriter> json;
  if (!o.jsonPath.empty()) {
    Result<std::unique_ptr<SequenceJsonWriter>> opened = SequenceJsonWriter::open(o.jsonPath);
    if (!opened) throw UserError(opened.error());
    json = std::move(opened.value());
  }
  std::uint64_t jsonRefused = 0;
  bool signalled = false;
  // What is taken (level, layers, lights): a change is logged once, with its reason (the
  // reason's numbers alone change with every StreamInfo's new error estimates)
  const auto choice = [&client] {
    return std::tuple(client.level(), client.layers(), client.receiver().lightsPerFrame());
  };
  auto chosen = choice();
  while (o.frames == 0 || frames < o.frames) {
    if (gListenStop.load()) {
      signalled = true;
      break;
    }
    std::optional<net::ClientFrame> frame = client.poll(std::chrono::milliseconds(100));
    // Every segment of the stream once: the first StreamInfo, a restarted or changed server.
    while (std::optional<std::string> event = client.takeEvent()) {
      if (announced) spdlog::info("{}: {}; taking {}", o.connect, *event, client.choiceReason());
    }
    if (!announced && client.info()) {
      const wire::StreamInfoData& info = *client.info();
      spdlog::info("{}: stream '{}' from {} ({} lights in {} layers and {} levels, {:g} fps); "
                   "taking {} (info after {:.1f} ms)",
                   o.connect, info.streamId, info.source, info.lightCount,
                   info.layerBoundaries.size(), info.levels.size(), info.fps,
                   client.choiceReason(),
                   std::chrono::duration<double, std::milli>(Clock::now() - start).count());
      chosen = choice();
      announced = true;
    }
    // A budget the stream cannot give (--level 9 of levels 0..4): refused, never another level
    if (!client.receiver().refusal().empty()) {
      if (json) (void)json->close();
      throw UserError(o.connect + ": " + client.receiver().refusal());
    }
    // A changed choice (byte rate, target error), once per change
    if (announced && choice() != chosen) {
      chosen = choice();
      spdlog::info("{}: now taking {}", o.connect, client.choiceReason());
    }
    // --print-stats: every Stats message of the server, one line each
    if (o.printStats) {
      if (const std::optional<wire::StatsData> st = client.takeStats()) {
        std::printf("stats %s\n", wire::describeStats(*st).c_str());
        std::fflush(stdout);
      }
    }
    if (!frame) {
      if (Clock::now() - lastFrameAt > timeout) {
        if (frames == 0) {
          if (json) (void)json->close();
          throw UserError(o.connect + ": no frame within " + fmt::format("{:g}", o.timeoutS) +
                          " s: " + noFrameReason(client, o.stream));
        }
        spdlog::warn("{}: no frame for {:g} s, stopping", o.connect, o.timeoutS);
        break;
      }
      if (client.serverSilent() != silent) {
        silent = !silent;
        if (silent) spdlog::warn("{}: server silent (no heartbeat)", o.connect);
        if (!silent) spdlog::info("{}: server back", o.connect);
      }
      continue;
    }
    lastFrameAt = Clock::now();
    ++frames;
    const std::uint64_t bytesNow = client.subscriber().received("").bytes;
    // Publish times are the server's monotonic clock: the same clock as ours on one host. Across
    // hosts, StreamInfo's wall-clock offset converts them (and the hosts' clocks must agree).
    const double latencyMs = (static_cast<double>(wire::monotonicNowNs()) -
                              static_cast<double>(frame->meta.publishTimeNs)) *
                             1e-6;
    const glm::dvec3 p = frame->lights.totalRgb();
    if (!o.quiet) {
      const std::string taken = frame->level >= 0 ? "level " + std::to_string(frame->level)
                                                  : "layers " + std::to_string(frame->layers);
      std::printf("seq %llu  latency %.2f ms  lights %zu/%zu  %s  power %.6g %.6g %.6g  "
                  "est.error %.4f  bytes %llu  missed %llu%s\n",
                  static_cast<unsigned long long>(frame->meta.sequence), latencyMs,
                  frame->lights.size(), frame->lightCount, taken.c_str(), p.x, p.y, p.z,
                  frame->estimatedError, static_cast<unsigned long long>(bytesNow),
                  static_cast<unsigned long long>(client.missedFrames()),
                  frame->sh() ? fmt::format("  sh0 {:.6g} {:.6g} {:.6g}", (*frame->sh())[0].x,
                                            (*frame->sh())[0].y, (*frame->sh())[0].z)
                                    .c_str()
                              : "");
      std::fflush(stdout);
    }
    if (json) {
      const ShCoefficients* sh = frame->sh() ? &*frame->sh() : nullptr;
      if (Status st = json->append(
              {frame->meta.sequence, std::move(frame->lights), std::move(frame->extents)}, sh);
          !st) {
        // The receiver refuses non-finite frames; anything else the writer refuses is
        // counted and left out, so the file stays valid.
        if (jsonRefused++ == 0) spdlog::warn("{}: not written to --json: {}", o.connect, st.error());
      }
    }
  }
  if (signalled) spdlog::info("{}: stopped by signal", o.connect);

  if (json) {
    JsonMeta meta;
    meta.set("stream", o.stream).set("missed", static_cast<std::int64_t>(client.missedFrames()));
    meta.set("rejected", static_cast<std::int64_t>(client.receiver().stats().rejectedTotal()));
    if (Status st = json->close(&meta); !st) throw UserError(st.error());
    spdlog::info("wrote {} frames to {}", json->frames(), o.jsonPath);
  }
  const wire::ReceiverStats& rs = client.receiver().stats();
  // Missed = replaced in the mailbox (this loop was busy: the newest frame wins) + lost (never
  // arrived whole). The byte rate: every byte received over the whole run (connect to end), and
  // the subscriber's last one-second window beside it.
  const double runSeconds = std::chrono::duration<double>(Clock::now() - start).count();
  const double meanBytesPerSecond =
      runSeconds > 0.0 ? static_cast<double>(client.subscriber().received("").bytes) / runSeconds
                       : 0.0;
  spdlog::info("{} frames, {} missed ({} replaced, {} lost), {} segments, {:.0f} bytes/s mean "
               "over the run ({:.1f} s; last second {:.0f} bytes/s)",
               frames, client.missedFrames(), rs.replaced, rs.lostFrames, rs.segments,
               meanBytesPerSecond, runSeconds, client.subscriber().bytesPerSecond());
  if (rs.rejectedTotal() > 0) spdlog::warn("{}: {}", o.connect, rs.describeRejections());
}

}  // namespace

void addListenCommand(CLI::App& app) {
  auto o = std::make_shared<ListenOptions>();
  CLI::App* cmd = app.add_subcommand(
      "listen", "Subscribe to a light stream: print every frame, optionally write the lights");
  cmd->add_option("--connect", o->connect, "ZeroMQ endpoint of a server or relay")->required();
  cmd->add_option("--stream", o->stream, "Stream id")->capture_default_str();
  addBudgetOptions(*cmd, o->budget);
  cmd->add_flag("--print-stats", o->printStats,
                "Print every Stats message of the server (fps, per-stage median/p99, drops, "
                "refusals), one line each");
  cmd->add_option("--frames", o->frames, "Stop after M frames (0: until silence)")
      ->capture_default_str()
      ->check(integerIn(0, std::int64_t{1} << 40));
  cmd->add_option("--timeout", o->timeoutS, "Give up after this many seconds without a frame")
      ->capture_default_str()
      ->check(inRange(0.001, 1e9));
  cmd->add_option("--json", o->jsonPath,
                  "Write the received lights as a sequence JSON, frame by frame as they arrive "
                  "(closed on exit, SIGINT and SIGTERM included)");
  cmd->add_option("--client-key", o->clientKey, "CURVE: this client's key file (keygen .key)");
  cmd->add_option("--server-key", o->serverKey, "CURVE: the server's public key file (.pub)");
  cmd->add_flag("-q,--quiet", o->quiet, "Do not print a line per frame");
  cmd->callback([o] { runListen(*o); });
}

}  // namespace ls::cli
