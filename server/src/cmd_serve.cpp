// lightstream-server serve: the whole pipeline live. source -> calibration -> unwarp ->
// sampling -> temporal filter -> layered light frames on a ZeroMQ PUB socket.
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
#include "ls/core/temporal_filter.h"
#include "ls/net/curve.h"
#include "ls/net/publisher.h"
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

std::uint64_t wallNs() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}
std::uint64_t monoNs() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

// Per-stage times of the last second, for the log and the stats topic.
struct StageTimes {
  double capture = 0, sample = 0, filter = 0, encode = 0, publish = 0, frame = 0;
  std::uint64_t frames = 0;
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

void runServe(ServeOptions& o) {
  const Size2 polar = parseSize(o.polar);
  if (!(o.fps > 0.0 && o.fps <= 1000.0)) throw UserError("--fps must be in (0, 1000]");
  o.sample.method = methodFromName(o.method);
  o.sample.pattern = patternFromName(o.pattern);
  const FilterKind filterKind = filterFromName(o.filter, o.fps);
  if (!wire::validStreamId(o.stream)) {
    throw UserError("--stream '" + o.stream + "': use letters, digits, '_', '.', '-'");
  }

  capture::CapturePipeline pipeline = openCapture(o.capture, o.fps, polar);
  net::PublisherOptions po;
  po.stream = o.stream;
  po.curve = curveOptions(o);
  Result<std::unique_ptr<net::Publisher>> bound = net::Publisher::bind(o.bind, po);
  if (!bound) throw UserError(bound.error());
  net::Publisher& pub = *bound.value();

  TemporalFilterOptions fo;
  fo.fps = o.fps;
  fo.kind = filterKind;
  TemporalFilter filter(fo);
  LightSampler sampler(o.sample);

  wire::StreamInfoData info;
  info.streamId = o.stream;
  info.source = pipeline.source().describe();
  info.calibration = o.capture.lensPath.empty() ? "lens: from the source" : "lens: " + o.capture.lensPath;
  info.calibration += o.capture.responsePath.empty() ? ", response: from the source"
                                                     : ", response: " + o.capture.responsePath;
  info.polarWidth = polar.width;
  info.polarHeight = polar.height;
  info.pattern = std::string(patternName(o.sample.pattern));
  info.method = std::string(methodName(o.sample.method));
  info.lightCount = o.sample.count;
  info.layerBoundaries = wire::layerBoundaries(o.sample.count);
  info.serverVersion = LS_VERSION;
  info.fps = static_cast<float>(o.fps);
  info.filter = o.filter;
  info.wallClockOffsetNs = wallNs() - monoNs();
  const std::string infoBytes = wire::encodeStreamInfo(info);
  pub.publish(wire::topicForInfo(o.stream), infoBytes);
  spdlog::info("serving {} on {} ({} lights in {} layers, {} at {:g} fps, filter {} delay {:.1f} ms)",
               info.source, pub.endpoint(), o.sample.count, info.layerBoundaries.size(),
               info.method, o.fps, o.filter, filter.delayMs());

  gStop.store(false);
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);

  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / o.fps));
  auto nextFrame = Clock::now();
  auto lastReport = Clock::now();
  StageTimes window;
  std::uint64_t sequence = 0;
  auto ms = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  while (!gStop.load() && (o.frames == 0 || sequence < o.frames)) {
    const auto t0 = Clock::now();
    std::optional<capture::CapturedFrame> frame = pipeline.next();
    if (!frame) break;
    const auto t1 = Clock::now();
    SampleResult r = sampler.sample(frame->map);
    const auto t2 = Clock::now();
    const LightSet lights = filter.process(r.lights, r.lights.totalRgb(), frame->capture_time_ns);
    const auto t3 = Clock::now();
    wire::FrameMeta meta;
    meta.streamId = o.stream;
    meta.sequence = sequence;
    meta.captureTimeNs = frame->capture_time_ns;
    meta.publishTimeNs = monoNs();  // the schema's clock: the capture host's monotonic one
    meta.fps = static_cast<float>(o.fps);
    meta.filter = o.filter;
    meta.filterDelayMs = static_cast<float>(filter.delayMs());
    Result<std::vector<wire::EncodedLayer>> layers = wire::encodeFrame(lights, meta);
    if (!layers) throw UserError("frame " + std::to_string(sequence) + ": " + layers.error());
    const auto t4 = Clock::now();
    for (const wire::EncodedLayer& layer : layers.value()) pub.publish(layer.topic, layer.bytes);
    const std::string hb = wire::encodeHeartbeat({o.stream, sequence, monoNs()});
    pub.heartbeat({reinterpret_cast<const std::uint8_t*>(hb.data()), hb.size()});
    const auto t5 = Clock::now();
    window.capture += ms(t0, t1);
    window.sample += ms(t1, t2);
    window.filter += ms(t2, t3);
    window.encode += ms(t3, t4);
    window.publish += ms(t4, t5);
    window.frame += ms(t1, t5);
    ++window.frames;
    ++sequence;

    // Once a second: StreamInfo again (late joiners also get it from the cache), statistics.
    if (t5 - lastReport >= std::chrono::seconds(1)) {
      const double n = static_cast<double>(window.frames);
      const std::string stats = fmt::format(
          "{{\"frames\": {}, \"fps\": {:.2f}, \"capture_ms\": {:.3f}, \"sample_ms\": {:.3f}, "
          "\"filter_ms\": {:.3f}, \"encode_ms\": {:.3f}, \"publish_ms\": {:.3f}, "
          "\"frame_ms\": {:.3f}, \"skipped\": {}, \"bytes_sent\": {}, \"dropped\": {}}}",
          sequence, n / std::chrono::duration<double>(t5 - lastReport).count(), window.capture / n,
          window.sample / n, window.filter / n, window.encode / n, window.publish / n,
          window.frame / n, pipeline.stats().skipped(), pub.stats().bytes, pub.stats().dropped);
      pub.publish(wire::topicForStats(o.stream), stats);
      pub.publish(wire::topicForInfo(o.stream), infoBytes);
      spdlog::info("stats {}", stats);
      window = StageTimes{};
      lastReport = t5;
    }
    // Pace to the frame rate (a camera that delivers slower paces itself).
    nextFrame += period;
    const auto now = Clock::now();
    if (nextFrame > now) {
      while (!gStop.load() && Clock::now() < nextFrame) {
        pub.pump(std::chrono::duration_cast<std::chrono::milliseconds>(
            std::min<Clock::duration>(nextFrame - Clock::now(), std::chrono::milliseconds(5))));
      }
    } else if (now - nextFrame > 4 * period) {
      nextFrame = now;  // far behind: do not try to catch up with a burst
    }
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  spdlog::info("stopped after {} frames{}; {}", sequence, gStop.load() ? " (signal)" : "",
               describeStats(pipeline.stats()));
  if (!pipeline.finalError().empty()) spdlog::warn("source: {}", pipeline.finalError());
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
