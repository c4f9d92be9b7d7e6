// lightstream-server listen: the smallest render-node client. Subscribes to the layers that a
// light budget needs, assembles each frame, prints it, and can write the received lights.
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/io/light_json.h"
#include "ls/net/curve.h"
#include "ls/net/subscriber.h"
#include "ls/wire/assembler.h"
#include "ls/wire/frame.h"

namespace ls::cli {
namespace {

struct ListenOptions {
  std::string connect;
  std::string stream = "default";
  std::size_t lights = 0;  // 0: not set
  int layers = -1;         // -1: not set (all)
  std::uint64_t frames = 0;  // 0: until SIGINT or silence
  double timeoutS = 10.0;    // give up after this long without a frame
  std::string jsonPath;
  std::string clientKey, serverKey;  // CURVE
  bool quiet = false;
};

// Publish times are the server's monotonic clock: the same clock as ours on one host. Across
// hosts, StreamInfo's wall-clock offset converts them (and the hosts' clocks must agree).
std::uint64_t monoNs() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

std::optional<net::CurveClientOptions> curveOptions(const ListenOptions& o) {
  if (o.clientKey.empty() && o.serverKey.empty()) return std::nullopt;
  if (o.clientKey.empty() || o.serverKey.empty()) {
    throw UserError("CURVE needs both --client-key (keygen .key) and --server-key (.pub)");
  }
  Result<net::KeyPair> client = net::readKeyFile(o.clientKey);
  if (!client) throw UserError(client.error());
  Result<net::KeyPair> server = net::readKeyFile(o.serverKey);
  if (!server) throw UserError(server.error());
  return net::CurveClientOptions{client.value(), server->publicKey};
}

void runListen(ListenOptions& o) {
  if (o.lights > 0 && o.layers >= 0) throw UserError("give --lights or --layers, not both");
  if (!wire::validStreamId(o.stream)) throw UserError("--stream '" + o.stream + "' is not valid");
  net::SubscriberOptions so;
  so.curve = curveOptions(o);
  Result<std::unique_ptr<net::Subscriber>> connected = net::Subscriber::connect(o.connect, so);
  if (!connected) throw UserError(connected.error());
  net::Subscriber& sub = *connected.value();
  // StreamInfo first (the publisher's last-value cache answers promptly), then the layers.
  if (Status st = sub.subscribe(wire::topicForInfo(o.stream)); !st) throw UserError(st.error());
  if (Status st = sub.subscribe(wire::topicForHeartbeat(o.stream)); !st) {
    throw UserError(st.error());
  }

  using Clock = std::chrono::steady_clock;
  const auto timeout = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o.timeoutS));
  std::optional<wire::StreamInfoData> info;
  int wantLayers = 0;   // layers 0 .. wantLayers-1
  std::size_t keep = 0; // lights kept per frame
  wire::FrameAssembler assembler;
  std::vector<LightFrame> received;
  std::optional<std::uint64_t> lastSeq, emittedSeq;
  std::uint64_t gaps = 0, frames = 0;
  auto lastFrameAt = Clock::now();
  const auto start = Clock::now();

  while (o.frames == 0 || frames < o.frames) {
    if (Clock::now() - lastFrameAt > timeout) {
      if (frames == 0) {
        throw UserError(o.connect + ": no frame within " + fmt::format("{:g}", o.timeoutS) +
                        " s (is the server running, and the stream id '" + o.stream + "'?)");
      }
      spdlog::warn("{}: silent for {:g} s, stopping", o.connect, o.timeoutS);
      break;
    }
    std::optional<net::Message> msg = sub.receive(std::chrono::milliseconds(100));
    if (!msg) continue;
    const std::span<const std::uint8_t> bytes(msg->payload.data(), msg->payload.size());
    if (msg->topic == wire::topicForInfo(o.stream)) {
      Result<wire::StreamInfoData> decoded = wire::decodeStreamInfo(bytes);
      if (!decoded) {
        spdlog::warn("stream info ignored: {}", decoded.error());
        continue;
      }
      const bool first = !info.has_value();
      info = decoded.value();
      if (first) {
        const auto& b = info->layerBoundaries;
        const int count = static_cast<int>(b.size());
        if (o.lights > 0) {
          wantLayers = wire::layersForLights(info->lightCount, o.lights);
          keep = std::min(o.lights, info->lightCount);
        } else {
          wantLayers = o.layers >= 0 ? std::min(o.layers + 1, count) : count;
          keep = wantLayers > 0 ? b[static_cast<std::size_t>(wantLayers - 1)] : 0;
        }
        for (int k = 0; k < wantLayers; ++k) {
          if (Status st = sub.subscribe(wire::topicForLayer(o.stream, k)); !st) {
            throw UserError(st.error());
          }
        }
        spdlog::info("{}: stream '{}' from {} ({} lights in {} layers, {} fps); taking {} layers, "
                     "{} lights (info after {:.1f} ms)",
                     o.connect, info->streamId, info->source, info->lightCount, count, info->fps,
                     wantLayers, keep,
                     std::chrono::duration<double, std::milli>(Clock::now() - start).count());
      }
      continue;
    }
    if (msg->topic.rfind(wire::topicForStream(o.stream), 0) != 0 || !info) continue;
    if (msg->topic == wire::topicForHeartbeat(o.stream) ||
        msg->topic == wire::topicForStats(o.stream)) {
      continue;
    }
    Result<wire::DecodedLayer> layer = wire::decodeLayer(bytes);
    if (!layer) {
      spdlog::warn("{}: message dropped: {}", msg->topic, layer.error());
      continue;
    }
    const std::uint64_t seq = layer->meta.sequence;
    if (emittedSeq && seq <= *emittedSeq) continue;  // a cache re-send of a frame we have
    assembler.add(std::move(layer.value()));
    std::optional<wire::AssembledFrame> frame = assembler.frame(wantLayers);
    if (!frame || frame->layers < wantLayers) continue;
    if (lastSeq && seq > *lastSeq + 1) gaps += seq - *lastSeq - 1;
    lastSeq = seq;
    emittedSeq = seq;
    lastFrameAt = Clock::now();
    ++frames;
    // Exactly the first `keep` lights, rescaled by N / keep.
    LightSet lights = frame->lights;
    if (keep < lights.size()) {
      lights = lights.prefix(keep);
    }
    std::size_t bytesNow = 0;
    for (const auto& [topic, c] : sub.receivedPerTopic()) bytesNow += c.bytes;
    const double latencyMs = (static_cast<double>(monoNs()) -
                              static_cast<double>(frame->meta.publishTimeNs)) * 1e-6;
    const glm::dvec3 p = lights.totalRgb();
    if (!o.quiet) {
      std::printf("seq %llu  latency %.2f ms  lights %zu/%zu  layers %d  power %.6g %.6g %.6g  "
                  "est.error %.4f  bytes %zu  gaps %llu\n",
                  static_cast<unsigned long long>(seq), latencyMs, lights.size(),
                  frame->lightCount, frame->layers, p.x, p.y, p.z, frame->estimatedError, bytesNow,
                  static_cast<unsigned long long>(gaps));
      std::fflush(stdout);
    }
    if (!o.jsonPath.empty()) received.push_back({seq, std::move(lights)});
  }

  if (!o.jsonPath.empty()) {
    JsonMeta meta;
    meta.set("stream", o.stream).set("gaps", static_cast<std::int64_t>(gaps));
    if (Status st = writeSequenceJson(o.jsonPath, received, &meta); !st) {
      throw UserError(st.error());
    }
  }
  spdlog::info("{} frames, {} missed (sequence gaps), {:.0f} bytes/s at the end", frames, gaps,
               sub.bytesPerSecond());
}

}  // namespace

void addListenCommand(CLI::App& app) {
  auto o = std::make_shared<ListenOptions>();
  CLI::App* cmd = app.add_subcommand(
      "listen", "Subscribe to a light stream: print every frame, optionally write the lights");
  cmd->add_option("--connect", o->connect, "ZeroMQ endpoint of a server or relay")->required();
  cmd->add_option("--stream", o->stream, "Stream id")->capture_default_str();
  auto* lights = cmd->add_option("--lights", o->lights,
                                 "Keep exactly the first N lights, rescaled (subscribes to the "
                                 "fewest layers that cover N)");
  cmd->add_option("--layers", o->layers, "Take layers 0..K (default: all)")->excludes(lights);
  cmd->add_option("--frames", o->frames, "Stop after M frames (0: until silence)")
      ->capture_default_str();
  cmd->add_option("--timeout", o->timeoutS, "Give up after this many seconds without a frame")
      ->capture_default_str();
  cmd->add_option("--json", o->jsonPath, "Write the received lights as a sequence JSON");
  cmd->add_option("--client-key", o->clientKey, "CURVE: this client's key file (keygen .key)");
  cmd->add_option("--server-key", o->serverKey, "CURVE: the server's public key file (.pub)");
  cmd->add_flag("-q,--quiet", o->quiet, "Do not print a line per frame");
  cmd->callback([o] { runListen(*o); });
}

}  // namespace ls::cli
