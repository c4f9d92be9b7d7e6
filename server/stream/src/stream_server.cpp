#include "ls/stream/stream_server.h"

#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <utility>

#include <spdlog/spdlog.h>

#include "ls/core/pacer.h"
#include "ls/core/stats.h"

namespace ls::stream {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::uint64_t kMaxCaptureAgeNs = 60'000'000'000;

double usBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

// Median and 99th percentile of a window of times (the upper rule of ls/core/stats.h).
wire::StageTimingData stage(const char* name, const std::vector<double>& v) {
  wire::StageTimingData s;
  s.name = name;
  if (v.empty()) return s;
  s.medianUs = upperPercentile(v, 50.0).value_or(0.0);
  s.p99Us = upperPercentile(v, 99.0).value_or(0.0);
  return s;
}

wire::StreamWriterOptions writerOptions(const StreamServerOptions& o) {
  wire::StreamWriterOptions w;
  w.info = o.info;
  w.info.method = std::string(methodName(o.processing.sample.method));
  w.info.pattern = std::string(patternName(o.processing.sample.pattern));
  w.info.lightCount = o.processing.sample.count;
  w.info.layerBoundaries = wire::layerBoundaries(o.processing.sample.count);
  w.info.fps = static_cast<float>(o.fps);
  w.layers = o.publishLayers;
  w.levels = o.publishLevels;
  w.levelWeighting = std::string(weightingName(o.processing.weighting));
  return w;
}

// The frame schedule of a non-camera source: frame k is due k / fps after the start; more than
// 4 frame periods behind, the schedule moves (no burst to catch up).
Pacer framePacer(double fps) {
  PacerOptions o;
  o.speed = fps > 0.0 ? 1.0 : 0.0;  // no rate: unpaced
  if (fps > 0.0) o.resyncAfter = std::chrono::nanoseconds(static_cast<std::int64_t>(4e9 / fps));
  o.maxStep = std::chrono::milliseconds(5);
  Pacer p(o);
  p.start();
  return p;
}
std::chrono::nanoseconds frameTime(double fps, std::uint64_t k) {
  if (!(fps > 0.0)) return std::chrono::nanoseconds(0);
  return std::chrono::nanoseconds(static_cast<std::int64_t>(static_cast<double>(k) * 1e9 / fps));
}

}  // namespace

StreamServer::StreamServer(capture::CapturePipeline& pipeline, wire::MessageSink& sink,
                           StreamServerOptions options, Idle idle)
    : pipeline_(pipeline),
      options_(std::move(options)),
      idle_(std::move(idle)),
      processor_([&] {
        FrameProcessorOptions p = options_.processing;
        p.filter.fps = options_.fps;
        // The levels on the wire are the cuts of the layers: n_k = layerBoundaries(N)[k]
        p.levels = options_.publishLevels ? wire::layerBoundaries(p.sample.count)
                                          : std::vector<std::size_t>{};
        return p;
      }()),
      writer_(sink, writerOptions(options_)) {
  writer_.setFilterDelayMs(static_cast<float>(processor_.delayMs()));
  wantLevels_ = std::make_unique<bool[]>(processor_.options().levels.size());
  windowStart_ = Clock::now();
}

Result<bool> StreamServer::step() {
  const auto t0 = Clock::now();
  // In place: the frame's map and buffers are reused from one frame to the next.
  if (!pipeline_.next(captured_)) return false;
  const auto t1 = Clock::now();
  if (Status st = publish(captured_, t0, t1, pipeline_.stats().skipped()); !st) {
    return Error{st.error()};
  }
  return true;
}

Status StreamServer::publish(const capture::CapturedFrame& frame, Clock::time_point captureStart,
                             Clock::time_point captureEnd, std::uint64_t skipped) {
  const auto t1 = Clock::now();
  skipped_ = skipped;
  checkChannels(frame);
  // Only what a subscriber or the recorder takes is computed (the sink answers from its
  // subscriptions; a recorder takes everything).
  const bool layers = options_.publishLayers && writer_.wantsLayers();
  const std::size_t levels = processor_.options().levels.size();
  for (std::size_t k = 0; k < levels; ++k)
    wantLevels_[k] = options_.publishLevels && writer_.wantsLevel(k);
  processor_.setDemand(layers, std::span<const bool>(wantLevels_.get(), levels));
  const FrameLights& lights = processor_.process(frame.map, frame.capture_time_ns);
  auto t2 = Clock::now();
  // The environment image before the frame's lists: a node that takes both has the picture
  // when the frame it belongs to arrives (one connection keeps the order), so its first frame
  // already stands in front of it.
  if (options_.backdropHz > 0.0) {
    if (writer_.wantsBackdrop()) {
      const auto period = std::chrono::duration<double>(1.0 / options_.backdropHz);
      if (!lastBackdrop_ || t2 - *lastBackdrop_ >= period) {
        Result<wire::EncodedEnvironment> e =
            writer_.writeBackdrop(frame.map, frame.capture_time_ns);
        if (!e) spdlog::warn("environment image: {}", e.error());
        lastBackdrop_ = t2;
        const auto t4 = Clock::now();
        backdrop_.push_back(usBetween(t2, t4));
        t2 = t4;
      }
    } else if (lastBackdrop_) {
      writer_.forgetBackdrop();
      lastBackdrop_.reset();
    }
  }
  // The frame's publish_time_ns: StreamWriter stamps it with this clock as writeFrame begins.
  const std::uint64_t publishNs = wire::monotonicNowNs();
  if (Status st = writer_.writeFrame(lights); !st) return st;
  const auto t3 = Clock::now();
  // Latency from capture, when the capture time is on this clock: before the publish time, by
  // less than a minute (a source with times of its own, e.g. from 0, gives none).
  const std::uint64_t captured = frame.capture_time_ns;
  if (captured > 0 && captured <= publishNs && publishNs - captured < kMaxCaptureAgeNs)
    latency_.push_back(static_cast<double>(publishNs - captured) * 1e-3);
  capture_.push_back(usBetween(captureStart, captureEnd));
  sample_.push_back(lights.sampleUs);
  filter_.push_back(lights.filterUs);
  cells_.push_back(lights.cellsUs);
  write_.push_back(usBetween(t2, t3));
  frame_.push_back(usBetween(t1, t3));
  ++windowFrames_;
  if (t3 - windowStart_ >= options_.statsInterval) writeStats(t3);
  return {};
}

// Once per appearance, not every frame: a hot region with its power in one channel.
void StreamServer::checkChannels(const capture::CapturedFrame& frame) {
  const std::string& what = options_.info.source.empty() ? options_.info.streamId
                                                         : options_.info.source;
  switch (channelCheck_.update(frame.map)) {
    case SingleChannelMonitor::Event::Appeared:
      spdlog::warn("{}: {}", what, channelCheck_.describe());
      break;
    case SingleChannelMonitor::Event::Cleared:
      spdlog::info("{}: the single-channel hot region is gone", what);
      break;
    case SingleChannelMonitor::Event::None: break;
  }
}

void StreamServer::writeStats(Clock::time_point now) {
  wire::StatsData s;
  s.framesSkipped = skipped_;
  s.windowFrames = windowFrames_;
  const double seconds = std::chrono::duration<double>(now - windowStart_).count();
  s.fps = seconds > 0.0 ? static_cast<float>(static_cast<double>(windowFrames_) / seconds) : 0.0f;
  // Per stage: median and p99 of the window's frames ("cells": the cell weights of every level
  // and the SH, only when levels are published)
  s.stages = {stage("capture", capture_), stage("sample", sample_), stage("filter", filter_)};
  if (options_.publishLevels) s.stages.push_back(stage("cells", cells_));
  s.stages.push_back(stage("write", write_));
  // The environment image's resampling and encoding, over the frames that wrote one.
  if (!backdrop_.empty()) s.stages.push_back(stage("backdrop", backdrop_));
  s.stages.push_back(stage("frame", frame_));
  s.frameTimeUs = s.stages.back().medianUs;
  s.singleChannelFrames = channelCheck_.framesSeen();
  const FrameLights& last = processor_.last();
  s.demandReported = true;
  s.layersComputed = options_.publishLayers && last.lightsComputed;
  for (const LightLevel& l : last.levels)
    if (l.computed) s.levelsComputed.push_back(static_cast<std::uint32_t>(l.count));
  if (!latency_.empty()) {
    const wire::StageTimingData l = stage("latency", latency_);
    s.captureToPublishP50Us = l.medianUs;
    s.captureToPublishP99Us = l.p99Us;
  }
  if (options_.statsExtra) options_.statsExtra(s);
  writer_.writeStats(s);
  if (options_.logStats) {
    const wire::StreamWriterCounters& c = writer_.counters();
    std::string stages;
    for (const wire::StageTimingData& t : s.stages)
      if (t.name != "frame")
        stages += fmt::format("{}{} {:.0f}/{:.0f}", stages.empty() ? "" : ", ", t.name,
                              t.medianUs, t.p99Us);
    std::string computed = s.layersComputed ? "layers" : "";
    for (std::uint32_t n : s.levelsComputed)
      computed += fmt::format("{}{}", computed.empty() ? "levels " : (computed == "layers" ? ", levels " : " "), n);
    const std::string latency =
        latency_.empty() ? std::string()
                         : fmt::format("; capture->publish p50/p99 us {:.0f}/{:.0f}",
                                       s.captureToPublishP50Us, s.captureToPublishP99Us);
    spdlog::info("{} frames, {:.1f} fps; median/p99 us: {}{}; computed: {}; {} skipped, {} bytes, {} dropped",
                 c.frames, s.fps, stages, latency,
                 computed.empty() ? "nothing (no subscriber)" : computed, s.framesSkipped, c.bytes,
                 c.dropped);
  }
  for (std::vector<double>* v :
       {&capture_, &sample_, &filter_, &cells_, &write_, &frame_, &latency_, &backdrop_})
    v->clear();
  windowFrames_ = 0;
  windowStart_ = now;
}

Result<StreamServerSummary> StreamServer::run(const std::atomic<bool>& stop) {
  if (options_.threads >= 2) return runPipelined(stop);
  StreamServerSummary summary;
  if (!writer_.writeInfo()) spdlog::warn("the sink refused the first StreamInfo");
  Pacer pacer = framePacer(options_.fps);
  std::uint64_t paced = 0;  // frames since the schedule's start
  while (!stop.load() && (options_.frames == 0 || writer_.counters().frames < options_.frames)) {
    Result<bool> more = step();
    if (!more) return Error{more.error()};
    if (!more.value()) break;
    if (!options_.pace) {
      if (idle_) idle_(std::chrono::milliseconds(0));
      continue;
    }
    // Pace to the frame rate; far behind, do not try to catch up with a burst (the Pacer).
    (void)pacer.wait(frameTime(options_.fps, ++paced), stop, idle_);
  }
  summary.frames = writer_.counters().frames;
  summary.stoppedBySignal = stop.load();
  summary.sourceError = pipeline_.finalError();
  return summary;
}

// Two slots handed between the capture thread (fills a Free slot, marks it Ready) and this
// thread (publishes the Ready slot, frees it), in turn: slot k holds frames k, k + 2, ...
Result<StreamServerSummary> StreamServer::runPipelined(const std::atomic<bool>& stop) {
  StreamServerSummary summary;
  if (!writer_.writeInfo()) spdlog::warn("the sink refused the first StreamInfo");
  struct Slot {
    capture::CapturedFrame frame;
    Clock::time_point start, end;
    std::uint64_t skipped = 0;
    bool ready = false;  // guarded by `mutex`
  };
  Slot slots[2];
  std::mutex mutex;
  std::condition_variable changed;
  bool ended = false;  // the capture thread is done (source ended, failed, limit or stop)
  bool quit = false;   // this thread is done: capture no more

  std::thread capture([&] {
    Pacer pacer = framePacer(options_.fps);
    std::uint64_t captured = 0;
    for (std::size_t k = 0;; k ^= 1) {
      {
        std::unique_lock lock(mutex);
        changed.wait(lock, [&] { return quit || !slots[k].ready; });
        if (quit) break;
      }
      if (stop.load() || (options_.frames != 0 && captured >= options_.frames)) break;
      Slot& slot = slots[k];
      slot.start = Clock::now();
      const bool more = pipeline_.next(slot.frame);
      slot.end = Clock::now();
      slot.skipped = pipeline_.stats().skipped();
      if (!more) break;
      ++captured;
      {
        std::lock_guard lock(mutex);
        slot.ready = true;
      }
      changed.notify_all();
      if (!options_.pace) continue;
      // Pace to the frame rate as one thread does (the same Pacer schedule), waiting on the
      // condition variable in steps of at most 5 ms: `stop` (a signal) notifies nobody.
      const Clock::time_point nextFrame = pacer.due(frameTime(options_.fps, captured));
      if (nextFrame > Clock::now()) {
        std::unique_lock lock(mutex);
        while (!quit && !stop.load() && Clock::now() < nextFrame) {
          changed.wait_until(lock, std::min(nextFrame, Clock::now() + std::chrono::milliseconds(5)));
        }
        if (quit) break;
      }
    }
    {
      std::lock_guard lock(mutex);
      ended = true;
    }
    changed.notify_all();
  });
  const auto finish = [&] {
    {
      std::lock_guard lock(mutex);
      quit = true;
    }
    changed.notify_all();
    if (capture.joinable()) capture.join();
  };
  struct JoinAtExit {  // also when publish() throws
    const decltype(finish)& f;
    ~JoinAtExit() { f(); }
  } joinAtExit{finish};

  for (std::size_t k = 0;; k ^= 1) {
    // Wait for slot k, serving the idle callback meanwhile (it runs on this thread only): the
    // frame wakes this thread at once; without one, the callback runs every 5 ms (as one thread
    // serves it in the pacing wait); timed wake-ups are dear in a VM, so no shorter.
    bool have = false;
    while (!stop.load()) {
      std::unique_lock lock(mutex);
      if (slots[k].ready || ended) {
        have = slots[k].ready;
        break;
      }
      if (idle_) {
        lock.unlock();
        idle_(std::chrono::milliseconds(0));
        lock.lock();
      }
      changed.wait_for(lock, std::chrono::milliseconds(5),
                       [&] { return slots[k].ready || ended; });
    }
    if (!have || stop.load()) break;
    const Slot& slot = slots[k];
    if (Status st = publish(slot.frame, slot.start, slot.end, slot.skipped); !st) {
      finish();
      return Error{st.error()};
    }
    {
      std::lock_guard lock(mutex);
      slots[k].ready = false;
    }
    changed.notify_all();
    if (!options_.pace && idle_) idle_(std::chrono::milliseconds(0));
  }
  finish();
  summary.frames = writer_.counters().frames;
  summary.stoppedBySignal = stop.load();
  summary.sourceError = pipeline_.finalError();
  return summary;
}

}  // namespace ls::stream
