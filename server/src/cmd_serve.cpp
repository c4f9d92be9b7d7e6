// lightstream-server serve: fills the options of the capture pipeline, the publisher and the
// StreamServer (server/stream), which runs the frame loop.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "capture_cli.h"
#include "cli_common.h"
#include "ls/cli/options.h"
#include "net_cli.h"
#include "processing_cli.h"
#include "ls/core/lights.h"
#include "ls/net/curve.h"
#include "ls/net/publisher.h"
#include "ls/record/mcap.h"
#include "ls/record/threaded_recorder.h"
#include "ls/stream/stream_server.h"
#include "ls/sysd/notifier.h"
#include "ls/wire/frame.h"

namespace ls::cli {
namespace {


// --weights of serve: what it publishes (the block's --weights picks one kind; serve can send both).
enum class ServeWeights { Equal, Cells, Both };
const cli::NameTable<ServeWeights> kServeWeights = {
    {"equal", ServeWeights::Equal}, {"cells", ServeWeights::Cells}, {"both", ServeWeights::Both}};

struct ServeOptions {
  CaptureCliOptions capture;
  SecureBindOptions secure{.bind = "tcp://127.0.0.1:5555"};  // loopback unless told otherwise
  // The shared block (processing_cli.h), at serve's own count: 648 lights = 8..648 in levels.
  ProcessingOptions processing{.lights = 648};
  ServeWeights weights = ServeWeights::Both;  // both: every client works
  std::string stream = "default";
  std::uint64_t frames = 0;  // 0: until SIGINT / SIGTERM
  // Capture/unwarp beside processing/writing: 2 stages, so more threads do not help.
  int threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 2u));
  std::string record;        // MCAP file recorded at the source (empty: none)
  double backdropHz = 1.0;         // environment image rate (0: none), at most 2 Hz
};

// Cameras pace the loop themselves (their next() waits for the newest frame); files, videos
// and the synthetic camera are paced to --fps.
bool isCamera(const std::string& source) {
  return source.starts_with("aravis:") || source.starts_with("libcamera:") ||
         source.starts_with("video:/dev/");
}

void runServe(ServeOptions& o) {
  // SIGINT / SIGTERM at any moment (main installs the handler before start-up; opening a
  // camera can take seconds) stop the server with a log line and exit 0.
  std::atomic<bool>& gStop = stopRequested();
  if (gStop.load()) {
    spdlog::info("stopped by signal during start-up");
    return;
  }
  const Size2 polar{o.processing.polar.width, o.processing.polar.height};
  if (!wire::validStreamId(o.stream)) {
    throw UserError("--stream '" + o.stream + "': use letters, digits, '_', '.', '-'");
  }
  if (!(o.backdropHz >= 0.0 && o.backdropHz <= 2.0))
    throw UserError("--backdrop-hz must be in [0, 2] (0: no environment image)");
  stream::StreamServerOptions so;
  so.backdropHz = o.backdropHz;
  so.processing = frameProcessorOptions(o.processing);
  // --weights: the equal-power progressive layers, the cell-weighted levels, or both
  so.processing.weighting = o.weights == ServeWeights::Equal ? Weighting::Equal : Weighting::Cells;
  so.publishLayers = o.weights != ServeWeights::Cells;
  so.publishLevels = o.weights != ServeWeights::Equal;
  so.fps = o.processing.fps;
  so.pace = !isCamera(o.capture.source);
  so.frames = o.frames;
  so.threads = o.threads;

  net::PublisherOptions po;
  po.stream = o.stream;
  po.curve = o.secure.curve();
  capture::CapturePipeline pipeline = openCapture(o.capture, o.processing.fps, polar);
  if (gStop.load()) {
    spdlog::info("stopped by signal during start-up");
    return;
  }
  logFdLimit("serve");
  net::Context context;  // outlives the publisher (declared before it)
  Result<std::unique_ptr<net::Publisher>> bound = net::Publisher::bind(context, o.secure.bind, po);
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
  info.filter = std::string(filterChoiceName(o.processing.filter));

  // --record: the publisher and the recorder take the same messages; the recorder queues them
  // for its own thread (compression and disk writes off the frame path). A failing disk stops
  // the recording with one line, a slow one drops what the queue cannot hold (counted, logged),
  // never the serving.
  wire::TeeSink tee;
  tee.add(pub);
  std::unique_ptr<record::ThreadedRecorder> recorder;
  if (!o.record.empty()) {
    record::McapWriterOptions ro;
    ro.library = std::string("lightstream-server ") + LS_VERSION;
    ro.onError = [](const std::string& e) { spdlog::error("record: {}", e); };
    Result<std::unique_ptr<record::McapWriter>> made = record::McapWriter::open(o.record, ro);
    if (!made) throw UserError(made.error());
    record::ThreadedRecorderOptions qo;
    qo.onOverflow = [path = o.record](std::uint64_t dropped) {
      spdlog::warn("record: {}: the disk is behind, the queue is full: {} messages dropped so far",
                   path, dropped);
    };
    recorder = std::make_unique<record::ThreadedRecorder>(std::move(made.value()), qo);
    tee.add(*recorder);
  }
  NetWatch watch("serve");
  // systemd (deploy/systemd): READY once the first frame went out, WATCHDOG from the loop,
  // STATUS each stats interval, STOPPING at the end; no-ops outside a notify service.
  sysd::Notifier sd;
  if (sd.enabled() || sd.unsupported()) spdlog::info("{}", sd.describe());
  // The publisher's refusals travel in the stats topic, so an operator sees them remotely.
  so.statsExtra = [&pub, &sd](wire::StatsData& s) {
    const net::PublisherStats ps = pub.stats();
    s.authRefused = ps.authRefused;
    s.subscriptionsRefused = ps.subscriptionsRefused;
    if (sd.enabled()) {
      sd.notifyStatus(fmt::format("{:.1f} fps, {} subscriptions, {} CURVE refused", s.fps,
                                  ps.subscriptions, ps.authRefused));
    }
  };
  stream::StreamServer server(pipeline, tee, so, [&](std::chrono::milliseconds wait) {
    pub.pump(wait);
    watch.check(pub.stats().authRefused);
    if (!sd.ready()) sd.notifyReady("serving " + info.source + " on " + pub.endpoint());
    sd.notifyWatchdog();
  });
  spdlog::info("serving {} on {} ({} lights in {} {}, {} at {:g} fps, filter {} delay {:.1f} ms)",
               info.source, pub.endpoint(), so.processing.sample.count,
               wire::layerBoundaries(so.processing.sample.count).size(),
               so.publishLayers && so.publishLevels ? "layers and as many cell levels"
               : so.publishLevels                  ? "cell levels"
                                                   : "layers",
               methodName(so.processing.sample.method), o.processing.fps, filterChoiceName(o.processing.filter),
               server.processor().delayMs());

  Result<stream::StreamServerSummary> done = server.run(gStop);
  sd.notifyStopping(done ? "stopping" : "stopping: " + done.error());
  if (recorder) {
    // Writes what is still queued. A failure, in close() too (the last chunk), has been logged
    // once by onError already.
    if (Status st = recorder->close(); st) {
      const record::ThreadedRecorderCounters q = recorder->counters();
      spdlog::info("recorded {} messages ({} chunks) to {}{}", recorder->writer().counters().messages,
                   recorder->writer().counters().chunks, o.record,
                   q.dropped > 0 ? fmt::format("; {} dropped, the queue was full", q.dropped) : "");
    }
  }
  if (!done) throw UserError(done.error());
  const net::PublisherStats ps = pub.stats();
  spdlog::info("publisher: {} subscriptions ({} refused), {} cache re-sends ({} deferred), "
               "{} CURVE clients admitted, {} refused",
               ps.subscriptions, ps.subscriptionsRefused, ps.cacheResends,
               ps.cacheResendsDeferred, ps.authAdmitted, ps.authRefused);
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
  addSecureBindOptions(*cmd, o->secure, "clients");
  addProcessingOptions(*cmd, o->processing, {.weights = false});
  addEnumOption(*cmd, "--weights", o->weights, kServeWeights,
                "equal: progressive layers of equal-power lights; cells: every level n_k "
                "(8, 24, 72, ...) as its own complete cell-weighted list on its own topic; "
                "both (studios mixing clients)");
  cmd->add_option("--stream", o->stream, "Stream id (topic prefix)")->capture_default_str();
  cmd->add_option("--frames", o->frames, "Stop after this many frames (0: run until SIGINT)")
      ->capture_default_str()
      ->check(integerIn(0, std::int64_t{1} << 40));
  cmd->add_option("--threads", o->threads,
                  "2: capture/unwarp of the next frame on a second thread while this one is "
                  "processed and written; 1: one thread (default: the cores present, at most 2)")
      ->capture_default_str()
      ->check(integerIn(1, 2));
  cmd->add_option("--backdrop-hz", o->backdropHz,
                  "Environment image (topic ls1/<id>/backdrop/, <= 16 KB) at most this often, Hz, "
                  "only while someone takes it; 0: none")
      ->capture_default_str()
      ->check(inRange(0, 1000));
  cmd->add_option("--record", o->record,
                  "Also record every published message to this MCAP file (at the source; written by its "
                  "own thread from a 64 MiB queue, drops counted if the disk falls behind)");
  cmd->callback([o] { runServe(*o); });
}

}  // namespace ls::cli
