// lightstream-server serve: fills the options of the capture pipeline, the publisher and the
// StreamServer (server/stream), which runs the frame loop.
#include <atomic>
#include <chrono>
#include <csignal>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "capture_cli.h"
#include "cli_common.h"
#include "ls/core/lights.h"
#include "ls/net/curve.h"
#include "ls/net/publisher.h"
#include "ls/stream/stream_server.h"
#include "ls/wire/frame.h"

namespace ls::cli {
namespace {

std::atomic<bool> gStop{false};
extern "C" void onStopSignal(int) { gStop.store(true); }

struct ServeOptions {
  CaptureCliOptions capture;
  std::string bind = "tcp://*:5555";
  double fps = 21.0;
  SampleOptions sample{648, Method::Havran, Pattern::HaltonRelaxed};
  std::string method = "havran";
  std::string pattern = "halton-relaxed";
  std::string filter = "fir";
  std::string polar = "360x90";
  std::string stream = "default";
  std::uint64_t frames = 0;  // 0: until SIGINT / SIGTERM
  std::string curveKey;      // server key file (keygen); empty: no security
  std::vector<std::string> allow;  // client .pub files admitted
};

std::optional<net::CurveServerOptions> curveOptions(const ServeOptions& o) {
  if (o.curveKey.empty()) {
    if (!o.allow.empty()) throw UserError("--allow needs --curve-key (the server's key file)");
    return std::nullopt;
  }
  Result<net::KeyPair> key = net::readKeyFile(o.curveKey);
  if (!key) throw UserError(key.error());
  net::CurveServerOptions c;
  c.secretKey = key->secretKey;
  for (const std::string& path : o.allow) {
    Result<net::KeyPair> client = net::readKeyFile(path);
    if (!client) throw UserError(client.error());
    c.allowedClientKeys.push_back(client->publicKey);
  }
  if (c.allowedClientKeys.empty()) {
    spdlog::warn("--curve-key without --allow: no client will be admitted");
  }
  return c;
}

// Cameras pace the loop themselves (their next() waits for the newest frame); files, videos
// and the synthetic camera are paced to --fps.
bool isCamera(const std::string& source) {
  return source.starts_with("aravis:") || source.starts_with("libcamera:") ||
         source.starts_with("video:/dev/");
}

void runServe(ServeOptions& o) {
  const Size2 polar = parseSize(o.polar);
  if (!(o.fps > 0.0 && o.fps <= 1000.0)) throw UserError("--fps must be in (0, 1000]");
  if (!wire::validStreamId(o.stream)) {
    throw UserError("--stream '" + o.stream + "': use letters, digits, '_', '.', '-'");
  }
  stream::StreamServerOptions so;
  so.processing.sample = o.sample;
  so.processing.sample.method = methodFromName(o.method);
  so.processing.sample.pattern = patternFromName(o.pattern);
  so.processing.filter.kind = filterFromName(o.filter, o.fps);
  so.fps = o.fps;
  so.pace = !isCamera(o.capture.source);
  so.frames = o.frames;

  capture::CapturePipeline pipeline = openCapture(o.capture, o.fps, polar);
  net::PublisherOptions po;
  po.stream = o.stream;
  po.curve = curveOptions(o);
  net::Context context;  // outlives the publisher (declared before it)
  Result<std::unique_ptr<net::Publisher>> bound = net::Publisher::bind(context, o.bind, po);
  if (!bound) throw UserError(bound.error());
  net::Publisher& pub = *bound.value();

  wire::StreamInfoData& info = so.info;
  info.streamId = o.stream;
  info.source = pipeline.source().describe();
  info.calibration = o.capture.lensPath.empty() ? "lens: from the source" : "lens: " + o.capture.lensPath;
  info.calibration += o.capture.responsePath.empty() ? ", response: from the source"
                                                     : ", response: " + o.capture.responsePath;
  info.polarWidth = polar.width;
  info.polarHeight = polar.height;
  info.serverVersion = LS_VERSION;
  info.filter = o.filter;

  stream::StreamServer server(pipeline, pub, so, [&pub](std::chrono::milliseconds wait) {
    pub.pump(wait);
  });
  spdlog::info("serving {} on {} ({} lights in {} layers, {} at {:g} fps, filter {} delay {:.1f} ms)",
               info.source, pub.endpoint(), so.processing.sample.count,
               wire::layerBoundaries(so.processing.sample.count).size(),
               methodName(so.processing.sample.method), o.fps, o.filter,
               server.processor().delayMs());

  gStop.store(false);
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  Result<stream::StreamServerSummary> done = server.run(gStop);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  if (!done) throw UserError(done.error());
  spdlog::info("stopped after {} frames{}; {}", done->frames,
               done->stoppedBySignal ? " (signal)" : "", describeStats(pipeline.stats()));
  if (!done->sourceError.empty()) spdlog::warn("source: {}", done->sourceError);
}

}  // namespace

void addServeCommand(CLI::App& app) {
  auto o = std::make_shared<ServeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "serve", "Run the pipeline live and publish layered light frames over ZeroMQ");
  cmd->add_option("--source", o->capture.source,
                  "files:GLOB, video:PATH|DEVICE, aravis:ID, libcamera:ID, synth:MAP")
      ->required();
  addCaptureOptions(*cmd, o->capture);
  cmd->add_option("--bind", o->bind, "ZeroMQ endpoint to publish on")->capture_default_str();
  cmd->add_option("--fps", o->fps, "Frame rate, Hz")->capture_default_str();
  cmd->add_option("-n,--lights", o->sample.count, "Lights per frame N (all layers)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--method", o->method, "havran | standard | median-cut")->capture_default_str();
  cmd->add_option("--pattern", o->pattern, "halton | halton-relaxed | sobol")
      ->capture_default_str();
  cmd->add_option("--filter", o->filter, "fir | iir | none")->capture_default_str();
  cmd->add_option("--polar", o->polar, "PolarMap size WxH")->capture_default_str();
  cmd->add_option("--stream", o->stream, "Stream id (topic prefix)")->capture_default_str();
  cmd->add_option("--frames", o->frames, "Stop after this many frames (0: run until SIGINT)")
      ->capture_default_str();
  cmd->add_option("--curve-key", o->curveKey,
                  "CURVE: the server's key file (keygen); clients must be in --allow");
  cmd->add_option("--allow", o->allow, "CURVE: client public key files (.pub) admitted");
  cmd->callback([o] { runServe(*o); });
}

}  // namespace ls::cli
