#include "ls/client/client_app.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <span>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "ls/client/budget_controller.h"
#include "ls/core/cluster.h"
#include "ls/client/light_input.h"
#include "ls/client/stats.h"
#include "ls/net/context.h"
#include "ls/net/curve.h"
#include "ls/net/stream_client.h"
#include "ls/render/context.h"
#include "ls/render/image_out.h"
#include "ls/render/renderer.h"
#include "ls/render/scene.h"
#include "ls/render/tonemap.h"
#include "ls/sysd/notifier.h"
#include "ls/wire/frame_receiver.h"
#include "ls/wire/stream_writer.h"

namespace ls::client {

std::atomic<bool>& stopRequested() {
  static std::atomic<bool> flag{false};
  return flag;
}

namespace {

using Clock = std::chrono::steady_clock;

/// Frames per second assumed between offline light lists (headless), for tone adaptation.
constexpr double kOfflineFps = 30.0;
/// A capture time more than this before its publish time is not on the capture host's clock.
constexpr std::uint64_t kMaxCaptureAgeNs = 60'000'000'000ull;
/// A capture-time gap between displayed frames longer than this is not adaptation time.
constexpr double kMaxAdaptGapSeconds = 1.0;
/// Largest framebuffer side accepted (GL implementations guarantee at least 16384).
constexpr int kMaxSide = 16384;

double secondsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::uint64_t wallNowNs() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

// --tonemap as applied: reinhard or none (unset: none for the linear EXR, reinhard for PNG).
std::string effectiveToneMap(const ClientOptions& o) {
  if (!o.toneMap.empty()) return o.toneMap;
  return o.format == "exr" ? "none" : "reinhard";
}

// One line of the server's Stats message: fps, per-stage median / p99, drops.
std::string describeServerStats(const wire::StatsData& s) {
  std::string line = fmt::format("server: {:.1f} fps, frame {:.0f} us", s.fps, s.frameTimeUs);
  for (const wire::StageTimingData& st : s.stages) {
    line += fmt::format(", {} {:.0f}/{:.0f} us", st.name, st.medianUs, st.p99Us);
  }
  line += fmt::format("; published {}, skipped {}, dropped {}", s.framesPublished,
                      s.framesSkipped, s.messagesDropped);
  return line;
}

}  // namespace

Status validateOptions(const ClientOptions& o) {
  if (o.connect.empty() == o.lightsJson.empty()) {
    return Error{"give exactly one light source: --connect ENDPOINT or --lights-json FILE"};
  }
  // The stream budget's own rules (counts >= 1 / >= 0, one of --lights/--layers/--level, ...)
  if (Result<wire::ReceiverBudget> b = wire::budgetFromRequest(o.budget); !b) return b.status();
  // A light list takes --lights N (its progressive prefix); layers, levels and rates are a
  // stream's.
  const wire::BudgetRequest& want = o.budget;
  if (!o.lightsJson.empty() && (want.layers || want.level || want.bytesPerSecond > 0.0 ||
                                want.targetError > 0.0)) {
    return Error{"--layers, --level, --rate and --target-error need --connect (a light list "
                 "takes --lights N)"};
  }
  if (!o.lightsJson.empty() && (!o.clientKey.empty() || !o.serverKey.empty())) {
    return Error{"--client-key/--server-key need --connect"};
  }
  if (o.roughness && (!(*o.roughness > 0.0f) || !(*o.roughness <= 1.0f))) {
    return Error{"--roughness must be in (0, 1]"};
  }
  if (o.exposureEv && (!std::isfinite(*o.exposureEv) || std::abs(*o.exposureEv) > 64.0)) {
    return Error{"--exposure must be a finite EV in [-64, 64]"};
  }
  if (!o.toneMap.empty() && o.toneMap != "reinhard" && o.toneMap != "none") {
    return Error{"--tonemap must be reinhard or none, not '" + o.toneMap + "'"};
  }
  // EXR is linear radiance (times 2^EV with --exposure): a tone map is never applied to it.
  if (o.format == "exr" && o.toneMap == "reinhard") {
    return Error{"--format exr writes linear radiance: --tonemap reinhard does not apply to it "
                 "(omit --tonemap, or give none; --exposure EV scales the values by 2^EV)"};
  }
  if (o.view != "normal" && o.view != "lights") {
    return Error{"--view must be normal or lights, not '" + o.view + "'"};
  }
  if (o.format != "png" && o.format != "exr") {
    return Error{"--format must be png or exr, not '" + o.format + "'"};
  }
  if (!(o.frameMs >= 0.0) || !std::isfinite(o.frameMs) || o.frameMs > 60000.0) {
    return Error{"--frame-ms must be a frame time in ms in [0, 60000] (0: off)"};
  }
  if (o.width < 1 || o.height < 1 || o.width > kMaxSide || o.height > kMaxSide) {
    return Error{fmt::format("--width and --height must be in [1, {}]", kMaxSide)};
  }
  if (!(o.timeoutSeconds > 0.0) || !std::isfinite(o.timeoutSeconds)) {
    return Error{"--timeout must be a positive number of seconds"};
  }
  if (o.printStats && o.connect.empty()) return Error{"--print-stats needs --connect"};
  return {};
}

struct ClientApp::Impl {
  ClientOptions o;
  std::vector<OfflineFrame> offline;
  std::unique_ptr<render::GlContext> gl;
  std::unique_ptr<render::Renderer> renderer;
  // The ZeroMQ context outlives the stream client (declared before it).
  std::unique_ptr<net::Context> netContext;
  std::unique_ptr<net::StreamClient> stream;
  Clock::time_point connectedAt;

  BudgetController budget;
  render::ToneAdaptation tone;
  render::RenderSettings settings;
  ClientStats stats;

  // --frame-ms / --rate on a stream with levels: the subscription moves between the levels and
  // the shadow maps on their own ladder (LevelBudget); otherwise `budget` above (a prefix or a
  // cluster of what arrives).
  LevelBudget levelBudget;
  bool levelMode = false;
  std::uint64_t levelSegment = std::numeric_limits<std::uint64_t>::max();  // set up for it
  std::size_t levelChangesSeen = 0;
  Clock::time_point lastRateCheck{};
  struct Switch {
    std::uint64_t askedFrame = 0;
    int from = -1, to = -1;
  };
  std::optional<Switch> switching;   // a level asked for, not yet shown
  int shownLevel = -1;               // the level of the lights drawn last
  std::uint64_t shownSequence = 0;

  LightSet received;             // the newest renderable light list (whole received prefix)
  bool receivedLevel = false;    // received is a complete level (unequal power: no prefixes)
  std::vector<float> receivedExtents;  // one angular radius per received light, or empty
  int receivedLevelIndex = -1;   // which level (-1: layers or a light list)
  std::uint64_t receivedSequence = 0;
  bool lightsChanged = true;     // received changed since the renderer got it
  BudgetLevel uploaded{};        // the level whose prefix the renderer holds
  std::size_t userCap = std::numeric_limits<std::size_t>::max();  // + / - keys
  std::uint64_t screenshots = 0;
  std::deque<Clock::time_point> renderStarts;  // the last two render() starts
  std::vector<std::uint8_t> rgba;
  std::vector<float> rgb;

  explicit Impl(const ClientOptions& options)
      : o(options), budget([&] {
          BudgetOptions b;
          b.targetMs = options.frameMs;
          b.maxShadows = options.shadows;
          return b;
        }()),
        levelBudget([&] {
          LevelBudgetOptions b;
          b.targetMs = options.frameMs;
          b.bytesPerSecond = options.budget.bytesPerSecond;
          b.maxShadows = options.shadows;
          return b;
        }()) {}

  Status init();
  Status loop();
  Status drawFrame(const std::optional<wire::FrameMeta>& meta, double dtSeconds);
  std::size_t prepareLevelFrame();
  std::size_t prepareBudgetFrame();
  void measureBudgetFrame(double frameMs);
  void measureLevelFrame(double frameMs, std::size_t shadowsAsked);
  void followLevels();
  void checkRate();
  void applyLevelChanges();
  Status writeOutput(std::uint64_t index);
  Status screenshot();
  void onKey(render::Key key, bool& quit);
  void finishStats(Clock::time_point firstDisplay, Clock::time_point lastDisplay);
};

Status ClientApp::Impl::init() {
  if (Status st = validateOptions(o); !st) return st;
  // Inputs first, so a bad file is reported before any window opens.
  if (!o.lightsJson.empty()) {
    Result<std::vector<OfflineFrame>> loaded = loadLightsJson(o.lightsJson);
    if (!loaded) return Error{loaded.error()};
    offline = std::move(loaded.value());
  }
  render::SceneOptions so;
  so.ground = o.ground;
  so.roughness = o.roughness;
  so.dataDir = o.dataDir;
  std::optional<render::Scene> scene;
  if (o.scene.empty()) {
    scene = render::Scene::builtIn(so);
    if (!scene->warning().empty()) spdlog::warn("{}", scene->warning());
  } else {
    Result<render::Scene> loaded = render::Scene::load(o.scene, so);
    if (!loaded) return Error{loaded.error()};
    scene = std::move(loaded.value());
  }
  if (!o.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec || !std::filesystem::is_directory(o.out)) {
      return Error{o.out.string() + ": cannot create the output folder" +
                   (ec ? ": " + ec.message() : std::string())};
    }
  }
  std::optional<net::CurveClientOptions> curve;
  if (!o.connect.empty()) {
    Result<std::optional<net::CurveClientOptions>> c = net::loadClientCurve(o.clientKey, o.serverKey);
    if (!c) return Error{c.error()};
    curve = std::move(c.value());
  }

  render::ContextOptions co;
  co.headless = o.headless;
  co.width = o.width;
  co.height = o.height;
  co.vsync = o.vsync;
  co.title = o.connect.empty() ? "lightstream: " + o.lightsJson.filename().string()
                               : "lightstream: " + o.connect;
  Result<std::unique_ptr<render::GlContext>> context = render::GlContext::create(co);
  if (!context) return Error{context.error()};
  gl = std::move(context.value());
  Result<std::unique_ptr<render::Renderer>> made = render::Renderer::create(*gl, *scene);
  if (!made) return Error{made.error()};
  renderer = std::move(made.value());
  if (!o.quiet) spdlog::info("renderer: {} ({})", gl->rendererName(), gl->platform());

  settings.shadowMaps = o.shadows;
  settings.clusterUnshadowed = o.cluster;
  settings.regionCulling = o.culling;
  settings.glossySets = o.glossySets;
  settings.toneMap = effectiveToneMap(o) == "none" ? render::ToneMap::None : render::ToneMap::Reinhard;
  settings.exposureEv = o.exposureEv;
  settings.lightsInset = o.lightsInset;
  settings.backdrop = o.backdrop;
  settings.lightsView = o.view == "lights";

  // Offline light lists are renders for tools: every moved map is redrawn each frame, so each
  // image is exact for its list; a stream spreads a changed list's redraws over frames.
  settings.shadowUpdateBudget = o.lightsJson.empty() ? o.shadowUpdates : 0;
  settings.softShadows = !o.hardShadows;
  stats.shadowUpdateBudget = settings.shadowUpdateBudget;
  stats.passCpuMs.resize(render::kPassCount);
  stats.passGpuMs.resize(render::kPassCount);
  for (std::size_t k = 0; k < render::kPassCount; ++k) {
    stats.passNames.emplace_back(render::passName(static_cast<render::Pass>(k)));
  }
  stats.renderer = gl->rendererName();
  stats.toneMap = effectiveToneMap(o);
  stats.budgetTargetMs = o.frameMs;

  if (!o.connect.empty()) {
    net::StreamClientOptions sc;
    sc.stream = o.stream;
    Result<wire::ReceiverBudget> budgetWanted = wire::budgetFromRequest(o.budget);
    if (!budgetWanted) return budgetWanted.status();  // validateOptions refused it already
    sc.budget = budgetWanted.value();
    // A frame-time or byte-rate budget moves the level itself (LevelBudget, requestLevel)
    sc.budget.adaptLevel = !(o.frameMs > 0.0 || o.budget.bytesPerSecond > 0.0);
    sc.subscriber.curve = curve;
    sc.backdrop = o.backdrop;
    netContext = std::make_unique<net::Context>();
    Result<std::unique_ptr<net::StreamClient>> connected =
        net::StreamClient::connect(*netContext, o.connect, sc);
    if (!connected) return Error{connected.error()};
    stream = std::move(connected.value());
    connectedAt = Clock::now();
    stats.source = "stream";
  } else {
    stats.source = "lights-json";
  }
  return {};
}

void ClientApp::Impl::onKey(render::Key key, bool& quit) {
  const double r = budget.options().stepRatio;
  const std::size_t now = std::min(userCap, received.size());
  switch (key) {
    case render::Key::Escape:
      quit = true;
      break;
    case render::Key::Minus:
      if (levelMode) {  // a level at a time
        (void)levelBudget.setCeiling(levelBudget.ceiling() - 1);
        if (!o.quiet) spdlog::info("light budget: at most level {}", levelBudget.ceiling());
        applyLevelChanges();
        break;
      }
      userCap = std::max<std::size_t>(1, static_cast<std::size_t>(std::floor(
                                             static_cast<double>(now) / r)));
      if (!o.quiet) spdlog::info("light budget: {} lights", std::min(userCap, received.size()));
      break;
    case render::Key::Plus:
      if (levelMode) {
        (void)levelBudget.setCeiling(levelBudget.ceiling() + 1);
        if (!o.quiet) spdlog::info("light budget: at most level {}", levelBudget.ceiling());
        applyLevelChanges();
        break;
      }
      userCap = static_cast<std::size_t>(std::ceil(static_cast<double>(std::max<std::size_t>(now, 1)) * r));
      if (userCap >= received.size()) userCap = std::numeric_limits<std::size_t>::max();
      if (!o.quiet) spdlog::info("light budget: {} lights", std::min(userCap, received.size()));
      break;
    case render::Key::S:
      if (Status st = screenshot(); !st) spdlog::warn("{}", st.error());
      break;
    case render::Key::Other:
      break;
  }
}

Status ClientApp::Impl::screenshot() {
  const std::filesystem::path dir = o.out.empty() ? std::filesystem::path(".") : o.out;
  std::filesystem::path path;
  do {
    path = dir / fmt::format("screenshot-{:04d}.png", screenshots++);
  } while (std::filesystem::exists(path));
  renderer->readDisplay(rgba);
  if (Status st = render::writePng(path, renderer->width(), renderer->height(), rgba); !st) {
    return st;
  }
  spdlog::info("screenshot: {}", path.string());
  return {};
}

Status ClientApp::Impl::writeOutput(std::uint64_t index) {
  if (o.format == "exr") {
    renderer->readLinear(rgb);
    // --exposure EV on linear output: the radiance times 2^EV (no tone map, no clamp)
    if (o.exposureEv) {
      const float scale = static_cast<float>(std::exp2(*o.exposureEv));
      for (float& v : rgb) v *= scale;
    }
    return render::writeExr(o.out / fmt::format("frame-{:06d}.exr", index), renderer->width(),
                            renderer->height(), rgb);
  }
  renderer->readDisplay(rgba);
  return render::writePng(o.out / fmt::format("frame-{:06d}.png", index), renderer->width(),
                          renderer->height(), rgba);
}

void ClientApp::Impl::measureBudgetFrame(double frameMs) {
  const BudgetLevel level = budget.level();
  if (stats.frames == 0) stats.budgetTrace.push_back({0, level.lights, level.shadows});
  const std::uint64_t windowsBefore = budget.windows();
  const bool changed = budget.update(frameMs);
  if (budget.windows() != windowsBefore) {
    stats.budgetWindows.push_back(
        {stats.frames + 1, level.lights, level.shadows, budget.lastMedianMs().value_or(0.0)});
  }
  if (changed) {
    const BudgetLevel next = budget.level();
    stats.budgetTrace.push_back({stats.frames + 1, next.lights, next.shadows});
    if (!o.quiet) {
      spdlog::info("budget: {} lights, {} shadow maps (median {:.2f} ms, target {:g} ms)",
                   next.lights, next.shadows, budget.lastMedianMs().value_or(0.0), o.frameMs);
    }
  }
}

void ClientApp::Impl::measureLevelFrame(double frameMs, std::size_t shadowsAsked) {
  const std::uint64_t windowsBefore = levelBudget.windows();
  (void)levelBudget.update(frameMs, receivedLevelIndex, shadowsAsked);
  if (levelBudget.windows() != windowsBefore) {
    stats.budgetWindows.push_back({stats.frames + 1, received.size(), shadowsAsked,
                                   levelBudget.lastMedianMs().value_or(0.0)});
  }
  applyLevelChanges();
}

// Every decision of the level budget: said once in the log and in the stats trace; the
// subscription follows the level (make-before-break, StreamClient::requestLevel).
void ClientApp::Impl::applyLevelChanges() {
  const std::vector<LevelChange>& changes = levelBudget.changes();
  for (; levelChangesSeen < changes.size(); ++levelChangesSeen) {
    const LevelChange& c = changes[levelChangesSeen];
    const bool start = stats.levelTrace.empty() || c.why.starts_with("start");
    stats.levelTrace.push_back({stats.frames, c.level, c.lights, c.shadows, c.why});
    stats.budgetTrace.push_back({stats.frames, c.lights, c.shadows});
    if (!start) ++stats.budgetChanges;
    if (!o.quiet) {
      spdlog::info("budget: level {} ({} lights), {} shadow maps: {}", c.level, c.lights, c.shadows,
                   c.why);
    }
  }
  if (!stream || !levelBudget.active()) return;
  const int want = levelBudget.level();
  const int now = stream->pendingLevel() >= 0 ? stream->pendingLevel() : stream->level();
  if (want == now) return;
  const std::string why = levelBudget.changes().empty() ? std::string("the budget")
                                                        : levelBudget.changes().back().why;
  if (!stream->requestLevel(want, why)) return;
  if (want == stream->level()) {
    switching.reset();  // back to the level still shown: the switch is called off
  } else {
    switching = Switch{stats.frames, stream->level(), want};
  }
}

// A new stream segment with levels: the level budget starts from the stream budget's choice.
void ClientApp::Impl::followLevels() {
  if (!stream || !stream->info()) return;
  const std::uint64_t segment = stream->receiver().segment();
  if (segment == levelSegment) return;
  levelSegment = segment;
  const bool wanted = o.frameMs > 0.0 || o.budget.bytesPerSecond > 0.0;
  const wire::StreamInfoData& info = *stream->info();
  if (!wanted || stream->level() < 0 || info.levels.empty()) {
    if (wanted && levelMode && !o.quiet) spdlog::info("budget: the stream has no levels now");
    levelMode = false;
    return;
  }
  // The highest level: the one --lights / --level / --layers / --target-error chose, or the
  // top with --rate (which then moves it) and without a stream budget.
  const wire::BudgetRequest& want = o.budget;
  const bool fixedCeiling = want.lights || want.level || want.layers ||
                            (want.targetError > 0.0 && !(want.bytesPerSecond > 0.0));
  const int top = static_cast<int>(info.levels.size()) - 1;
  levelMode = levelBudget.setLevels(info.levels, stream->level(), fixedCeiling ? stream->level() : top);
  switching.reset();
  lastRateCheck = Clock::now();
  applyLevelChanges();
}

// --rate: once a rate window has been measured on the level alone, the budget may move it.
void ClientApp::Impl::checkRate() {
  if (!levelMode || !(o.budget.bytesPerSecond > 0.0) || stream->pendingLevel() >= 0 ||
      stream->level() != levelBudget.level())
    return;
  const auto window = std::chrono::duration<double>(1.0);  // the subscriber's rate window
  if (Clock::now() - lastRateCheck < window) return;
  const std::optional<double> measured = stream->measuredLevelBytesPerSecond(stream->level());
  if (!measured) return;
  lastRateCheck = Clock::now();
  (void)levelBudget.updateRate(*measured, stream->measuredOtherBytesPerSecond());
  applyLevelChanges();
}

// The level mode: the lights as they arrive (one complete level), the shadow maps of the ladder.
std::size_t ClientApp::Impl::prepareLevelFrame() {
  if (lightsChanged) {
    // A complete level with its lights' extents (the penumbrae), when the stream carries them.
    renderer->setLights(received, receivedExtents.size() == received.size()
                                      ? std::span<const float>(receivedExtents)
                                      : std::span<const float>());
    lightsChanged = false;
  }
  if (receivedLevelIndex != shownLevel && shownLevel >= 0 && !o.quiet) {
    spdlog::info("subscription: level {} -> {} ({} lights) shown at frame {}{}", shownLevel,
                 receivedLevelIndex, received.size(), stats.frames,
                 switching ? fmt::format(", asked at frame {}", switching->askedFrame) : "");
  }
  if (receivedLevelIndex != shownLevel && shownLevel >= 0) {
    stats.levelSwitches.push_back({switching ? switching->askedFrame : stats.frames, stats.frames,
                                   shownLevel, receivedLevelIndex, shownSequence,
                                   receivedSequence});
    if (switching && switching->to == receivedLevelIndex) switching.reset();
  }
  shownLevel = receivedLevelIndex;
  shownSequence = receivedSequence;
  return levelBudget.shadows();
}

// Without levels (or without a budget): a prefix or a cluster of what arrived (BudgetController).
std::size_t ClientApp::Impl::prepareBudgetFrame() {
  budget.setAvailable(std::min(userCap, received.size()));
  const BudgetLevel level = budget.level();
  if (lightsChanged || !(level == uploaded)) {
    // Fewer lights than received: an equal-power list's progressive prefix; a level's lights
    // carry their own cells' power, so they are merged (clustered, power summed) instead.
    // Extents (penumbrae): a cluster gets the disc equivalent to its members' (mergedExtents),
    // a prefix its lights' own.
    const bool extents = receivedExtents.size() == received.size();
    if (receivedLevel && level.lights < received.size()) {
      ClusterOptions co;
      co.budget = level.lights;
      const ClusterResult clusters = clusterLights(received, co);
      const std::vector<float> merged =
          extents ? mergedExtents(received, receivedExtents, clusters) : std::vector<float>();
      renderer->setLights(clusters.lights, merged);
    } else {
      const std::span<const float> own(receivedExtents);
      renderer->setLights(prefixOf(received, level.lights),
                          extents ? own.first(std::min(level.lights, own.size()))
                                  : std::span<const float>());
    }
    uploaded = level;
    lightsChanged = false;
  }
  return level.shadows;
}

// Draws the current lights at the budget's level, presents, measures, adapts.
Status ClientApp::Impl::drawFrame(const std::optional<wire::FrameMeta>& meta, double dtSeconds) {
  const std::size_t shadowsAsked = levelMode ? prepareLevelFrame() : prepareBudgetFrame();
  settings.shadowMaps = shadowsAsked;
  const bool adapt = settings.toneMap == render::ToneMap::Reinhard && !settings.exposureEv;
  if (adapt && !tone.initialised()) {
    // The very first frame: measure the scene once so it does not start from a guess.
    (void)renderer->render(settings);
    tone.update(renderer->logAverageLuminance(), 1.0);
  }
  settings.adaptedLogAverage = tone.adapted();
  const Clock::time_point renderStart = Clock::now();
  const render::FrameTiming timing = renderer->render(settings);
  gl->swapBuffers();
  if (meta && stream && stream->info()) {
    // Displayed, on the capture host's monotonic clock: our wall clock - its wall offset.
    const double displayedNs = static_cast<double>(wallNowNs()) -
                               static_cast<double>(stream->info()->wallClockOffsetNs);
    // A capture time on that clock lies before the publish time, by less than a minute; a
    // source with a timeline of its own (the synthetic camera counts frames / fps) does not,
    // and its latency is measured from the publish time instead (said once, and in the stats).
    const bool captureOnHostClock = meta->captureTimeNs <= meta->publishTimeNs &&
                                    meta->publishTimeNs - meta->captureTimeNs < kMaxCaptureAgeNs;
    if (!captureOnHostClock && !stats.latencyFromPublish) {
      stats.latencyFromPublish = true;
      if (!o.quiet) {
        spdlog::info("{}: capture times are not on the server's clock (a synthetic source?); "
                     "latency is measured from the publish time",
                     o.connect);
      }
    }
    const std::uint64_t from = captureOnHostClock ? meta->captureTimeNs : meta->publishTimeNs;
    (captureOnHostClock ? stats.latencyMs : stats.publishLatencyMs)
        .push_back((displayedNs - static_cast<double>(from)) * 1e-6);
  }
  // The timer query read now measured the GPU work of one of the last two frames, which lies
  // between the start of the render two frames ago and now: a reading longer than that (Mesa's
  // first query can return a time from its own epoch) is not a frame time, and the CPU time of
  // this frame is used instead.
  const bool gpuValid =
      timing.gpuMs >= 0.0 && renderStarts.size() == 2 &&
      timing.gpuMs <= std::chrono::duration<double, std::milli>(Clock::now() - renderStarts.front()).count();
  renderStarts.push_back(renderStart);
  if (renderStarts.size() > 2) renderStarts.pop_front();
  // render() ends by reading the log-average back, which waits for the GPU: its CPU time holds
  // the frame's GPU work. A GPU reading above it spans idle time between frames (llvmpipe runs
  // a query's commands when the next frame flushes them, so its readings jump by whole stream
  // periods); the smaller of the two is the frame's cost.
  const double frameMs = gpuValid ? std::min(timing.gpuMs, timing.cpuMs) : timing.cpuMs;
  if (gpuValid) ++stats.gpuTimedFrames;
  stats.frameMs.push_back(frameMs);
  const render::FrameInfo& used = renderer->lastFrame();
  stats.lightsUsed.push_back(static_cast<double>(used.lights));
  stats.shadowsUsed.push_back(static_cast<double>(used.shadowMaps));
  stats.shadowRedrawn.push_back(static_cast<double>(used.shadowRedrawn));
  stats.shadowStaleFramesMax = std::max(stats.shadowStaleFramesMax, used.shadowStaleFrames);
  if (used.prepared) ++stats.preparedFrames;
  for (std::size_t k = 0; k < render::kPassCount; ++k) {
    stats.passCpuMs[k].push_back(used.passCpuMs[k]);
    stats.passGpuMs[k].push_back(used.passGpuMs[k]);
  }
  if (levelMode) {
    measureLevelFrame(frameMs, shadowsAsked);
  } else {
    measureBudgetFrame(frameMs);
  }
  if (adapt) tone.update(renderer->logAverageLuminance(), dtSeconds);
  if (o.headless && !o.out.empty()) {
    if (Status st = writeOutput(stats.frames); !st) return st;
  }
  ++stats.frames;
  return {};
}

void ClientApp::Impl::finishStats(Clock::time_point firstDisplay, Clock::time_point lastDisplay) {
  if (stats.frames > 0) stats.seconds = secondsBetween(firstDisplay, lastDisplay);
  stats.glErrors = gl->glErrors();
  stats.streamLights = received.size();
  if (!levelMode) stats.budgetChanges = budget.changes();
  if (stream && stream->info()) stats.levelLadder = stream->info()->levels;
  stats.shadowLadder = levelBudget.shadowLadder();
  stats.levelMode = levelMode;
  stats.frameClock = stats.gpuTimedFrames == 0              ? "cpu"
                     : stats.gpuTimedFrames == stats.frames ? "gpu"
                                                            : "gpu+cpu";
  if (stream) {
    const wire::ReceiverStats& rs = stream->receiver().stats();
    stats.layersSubscribed = stream->layers();
    stats.levelSubscribed = stream->level();
    stats.budgetChoice = stream->choiceReason();
    stats.bytes = stream->subscriber().received("").bytes;
    const double s = secondsBetween(connectedAt, Clock::now());
    stats.bytesPerSecond = s > 0.0 ? static_cast<double>(stats.bytes) / s : 0.0;
    stats.backdropImages = rs.backdrops;
    stats.backdropBytes = rs.backdropBytes;
    stats.backdropBytesPerSecond =
        s > 0.0 ? static_cast<double>(rs.backdropBytes) / s : 0.0;
    stats.rejectedTotal = rs.rejectedTotal();
    for (std::size_t r = 0; r < rs.rejected.size(); ++r) {
      if (rs.rejected[r] > 0) {
        stats.rejected[wire::rejectReasonName(static_cast<wire::RejectReason>(r))] = rs.rejected[r];
      }
    }
    stats.zmqMalformed = stream->subscriber().malformed();
    stats.framesNotShown = stream->missedFrames();
    stats.skippedByRenderer = rs.replaced;
    stats.lostFrames = rs.lostFrames;
    stats.segments = rs.segments;
  }
}

Status ClientApp::Impl::loop() {
  const auto timeout = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o.timeoutSeconds));
  const Clock::time_point start = Clock::now();
  Clock::time_point lastFrameAt = start, lastDisplay = start, firstDisplay = start;
  Clock::time_point lastServerStats = start;
  Clock::time_point silentSince = start;
  std::optional<std::uint64_t> lastCaptureNs;
  std::uint64_t lastSegment = 0;
  std::uint64_t streamFrames = 0;
  std::size_t offlineIndex = 0;
  bool announced = false, silent = false, quit = false, refusedWarned = false;
  std::uint64_t lastStatsSequence = std::numeric_limits<std::uint64_t>::max();
  Status result;
  // systemd (deploy/systemd/lightstream-client.service): READY once a frame is shown, WATCHDOG
  // from this loop, STOPPING at the end; no-ops outside a notify service.
  sysd::Notifier sd;
  if (sd.enabled() || sd.unsupported()) spdlog::info("{}", sd.describe());

  while (!quit && !stopRequested().load()) {
    sd.notifyWatchdog();
    if (o.frames > 0 && stats.frames >= o.frames) break;
    gl->pollEvents();
    while (std::optional<render::Key> key = gl->takeKey()) onKey(*key, quit);
    if (quit || gl->shouldClose()) break;

    std::optional<wire::FrameMeta> shownMeta;
    double dt = 1.0 / kOfflineFps;
    bool draw = !o.headless;  // a window redraws continuously (resizes, adaptation, keys)
    if (!offline.empty()) {
      if (o.headless && o.frames == 0 && offlineIndex >= offline.size()) break;
      // Headless: one list per frame (wrapping for --frames beyond the file); a window cycles.
      if (o.headless || offlineIndex == 0 || offline.size() > 1) {
        const OfflineFrame& file = offline[offlineIndex % offline.size()];
        const LightSet& list = file.lights;
        received = o.budget.lights ? prefixOf(list, static_cast<std::size_t>(*o.budget.lights))
                                   : list;
        receivedExtents.assign(file.extents.begin(),
                               file.extents.begin() + static_cast<std::ptrdiff_t>(std::min(
                                                          file.extents.size(), received.size())));
        lightsChanged = true;
        ++offlineIndex;
      }
      draw = true;
    } else {
      const auto wait = std::chrono::milliseconds(o.headless ? 100 : (streamFrames ? 0 : 10));
      std::optional<net::ClientFrame> frame = stream->poll(wait);
      if (std::optional<wire::EnvironmentImageData> env = stream->takeBackdrop())
        renderer->setBackdrop({env->width, env->height, std::move(env->rgb)});
      while (std::optional<std::string> event = stream->takeEvent()) {
        if (announced && !o.quiet) {
          spdlog::info("{}: {}; taking {}", o.connect, *event, stream->choiceReason());
        }
      }
      if (!announced && stream->info()) {
        const wire::StreamInfoData& info = *stream->info();
        if (!o.quiet) {
          spdlog::info("{}: stream '{}' from {} ({} lights in {} layers and {} levels, {:g} "
                       "fps)",
                       o.connect, info.streamId, info.source, info.lightCount,
                       info.layerBoundaries.size(), info.levels.size(), info.fps);
        }
        announced = true;
        if (!o.quiet && !stream->choiceReason().empty()) {
          spdlog::info("{}: taking {}", o.connect, stream->choiceReason());
        }
      }
      // A budget the stream cannot give (--level 9 of levels 0..4): refused, never another level
      if (!stream->receiver().refusal().empty()) {
        result = Error{o.connect + ": " + stream->receiver().refusal()};
        break;
      }
      followLevels();
      checkRate();
      if (o.printStats) {
        const auto& st = stream->receiver().lastStats();
        if (st && st->sequence != lastStatsSequence &&
            Clock::now() - lastServerStats >= std::chrono::seconds(1)) {
          std::printf("%s\n", describeServerStats(*st).c_str());
          std::fflush(stdout);
          lastStatsSequence = st->sequence;
          lastServerStats = Clock::now();
        }
      }
      if (frame) {
        lastFrameAt = Clock::now();
        const bool resumed = silent;
        if (silent) {
          silent = false;
          spdlog::info("{}: server back after {:.1f} s, resuming at frame {}", o.connect,
                       secondsBetween(silentSince, lastFrameAt), stats.frames);
        }
        if (!renderable(frame->lights)) {
          ++stats.nonFiniteRefused;
          if (!refusedWarned) spdlog::warn("{}: refused a light list with non-finite values", o.connect);
          refusedWarned = true;
        } else {
          receivedLevel = frame->level >= 0;
          receivedLevelIndex = frame->level;
          receivedSequence = frame->meta.sequence;
          received = std::move(frame->lights);
          receivedExtents = std::move(frame->extents);
          lightsChanged = true;
          shownMeta = frame->meta;
          // Adaptation follows the capture clock between the frames displayed (frames replaced
          // unseen count: the eye saw their time); after a silence or in a new segment (a
          // restarted server) the new light starts adapting at this frame, as if one frame
          // period had passed, not the length of the silence.
          const double period = frame->meta.fps > 0.0f ? 1.0 / frame->meta.fps : 1.0 / kOfflineFps;
          dt = period;
          if (lastCaptureNs && frame->meta.captureTimeNs > *lastCaptureNs &&
              frame->segment == lastSegment && !resumed) {
            const double gap = static_cast<double>(frame->meta.captureTimeNs - *lastCaptureNs) * 1e-9;
            if (gap <= kMaxAdaptGapSeconds) dt = gap;
          }
          lastSegment = frame->segment;
          lastCaptureNs = frame->meta.captureTimeNs;
          ++streamFrames;
          draw = true;
        }
      } else {
        if (stream->serverSilent() && !silent && streamFrames > 0) {
          silent = true;
          silentSince = lastFrameAt;
          ++stats.serverSilences;
          spdlog::warn("{}: server silent; keeping the last {} lights", o.connect, received.size());
        }
        const bool timedOut = Clock::now() - lastFrameAt > timeout;
        if (timedOut && streamFrames == 0) {
          const wire::ReceiverStats& rs = stream->receiver().stats();
          std::string why;
          if (rs.rejectedTotal() > 0) {
            why = "every message was refused: " + rs.describeRejections();
          } else if (stream->subscriber().malformed() > 0) {
            why = std::to_string(stream->subscriber().malformed()) + " malformed ZeroMQ messages";
          } else if (rs.messages == 0) {
            why = "nothing arrived (is the server running, its CURVE key and allowlist right, the "
                  "stream id '" + o.stream + "'?)";
          } else {
            why = std::to_string(rs.messages) + " messages but no complete frame";
          }
          result = Error{o.connect + ": no frame within " + fmt::format("{:g}", o.timeoutSeconds) +
                         " s: " + why};
          break;
        }
        if (timedOut && o.headless) {
          spdlog::warn("{}: no frame for {:g} s, stopping", o.connect, o.timeoutSeconds);
          break;
        }
      }
      if (!o.headless) {
        // A window: the time between displays drives adaptation.
        dt = secondsBetween(lastDisplay, Clock::now());
      }
    }
    if (!draw) continue;
    if (Status st = drawFrame(shownMeta, dt); !st) {
      result = st;
      break;
    }
    lastDisplay = Clock::now();
    if (stats.frames == 1) firstDisplay = lastDisplay;
    if (!sd.ready()) {
      sd.notifyReady("rendering " + (o.connect.empty() ? o.lightsJson.string() : o.connect));
    }
  }
  sd.notifyStopping();
  if (stopRequested().load() && !o.quiet) spdlog::info("stopped by signal");
  finishStats(firstDisplay, lastDisplay);
  if (stream && !o.quiet) {
    const wire::ReceiverStats& rs = stream->receiver().stats();
    spdlog::info("{} frames displayed, {} stream frames, {} not shown ({} skipped by the "
                 "renderer while busy, {} lost on the way), {} segments",
                 stats.frames, streamFrames, stream->missedFrames(), rs.replaced, rs.lostFrames,
                 rs.segments);
    if (rs.rejectedTotal() > 0) spdlog::warn("{}: {}", o.connect, rs.describeRejections());
  }
  if (!o.stats.empty()) {
    if (Status st = writeStatsJson(o.stats, stats); !st && result) result = st;
  }
  return result;
}

ClientApp::ClientApp(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ClientApp::~ClientApp() {
  if (!impl_) return;
  // The stream client before its ZeroMQ context, the renderer before its GL context.
  impl_->stream.reset();
  impl_->netContext.reset();
  impl_->renderer.reset();
  impl_->gl.reset();
}

Result<std::unique_ptr<ClientApp>> ClientApp::create(const ClientOptions& options) {
  auto impl = std::make_unique<Impl>(options);
  if (Status st = impl->init(); !st) return Error{st.error()};
  return std::unique_ptr<ClientApp>(new ClientApp(std::move(impl)));
}

Status ClientApp::run() { return impl_->loop(); }

}  // namespace ls::client
