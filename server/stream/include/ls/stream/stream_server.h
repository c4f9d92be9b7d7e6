#pragma once
// StreamServer: the capture server's frame loop. source -> calibration/unwarp (CapturePipeline)
// -> FrameProcessor -> StreamWriter -> MessageSink (a Publisher, a recorder, a tee of both, a
// memory sink in tests). `serve` fills its options and runs it; nothing else loops over frames.
//
// Pacing: a camera paces itself (next() blocks until its newest frame; nothing else waits, so no
// stale buffer queues up behind a sleep); a file or synthetic source is paced to options.fps.
// While waiting, the idle callback runs (the Publisher serves subscriptions there). Statistics:
// per-stage medians and p99 over about a second, and the latency from capture (publish time
// minus the frame's capture time, when the source stamps the host's monotonic clock), as the
// schema's Stats message on the sink and one log line. Every frame's map is checked for
// single-channel hot regions (clipped or damaged channels, ls/core/channel_check.h): a warning
// when one appears, a line when it clears, and the frames that had one counted in Stats. Before
// each frame the sink is asked what it takes (MessageSink::wants: the publisher's
// subscriptions; a recorder takes everything) and only that is computed
// (FrameProcessor::setDemand); Stats says what the last frame computed. The environment image
// (options.backdropHz, wire/environment.h) is encoded from the frame's map at most that often
// and only while the sink takes its topic (a subscriber of it, or a recorder); when no one
// does, the sink forgets its last value.
//
// Threads (options.threads >= 2): capture/unwarp of frame t + 1 (CapturePipeline::next on a
// second thread, into the other of two CapturedFrame slots) overlaps processing and writing of
// frame t on the calling thread; the idle callback, the processor and the sink stay on the
// calling thread. The capture thread paces a non-camera source; stop, the frame limit, the end
// of the source and errors end the loop with the same summary and frames written as one thread
// (at stop, a frame already captured but not yet processed is dropped, never written).
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "ls/capture/pipeline.h"
#include "ls/core/channel_check.h"
#include "ls/core/frame_processor.h"
#include "ls/core/result.h"
#include "ls/wire/sink.h"
#include "ls/wire/stream_writer.h"

namespace ls::stream {

struct StreamServerOptions {
  /// N, method, pattern, filter (its fps is set from fps), weighting of the levels; the levels
  /// themselves are set by the server (layerBoundaries(N) when publishLevels).
  FrameProcessorOptions processing;
  /// The progressive layers of the whole equal-power list (`serve --weights equal` or `both`).
  bool publishLayers = true;
  /// Every level n_k of the layer boundaries as its own complete list on its level topic,
  /// weighted by processing.weighting (`serve --weights cells` or `both`).
  bool publishLevels = false;
  double fps = 21.0;                 ///< nominal frame rate, Hz (pacing of non-camera sources)
  bool pace = true;                  ///< false for cameras: the source paces the loop
  std::uint64_t frames = 0;          ///< stop after this many frames (0: until stop)
  /// The stream's description (stream id, source, calibration, ...); light count, layers,
  /// method, pattern, filter and fps are filled in by the server.
  wire::StreamInfoData info;
  /// 1: capture, process and write on the calling thread; 2 (more do not help: two stages):
  /// capture/unwarp on a second thread, overlapped with processing and writing.
  int threads = 1;
  std::chrono::milliseconds statsInterval{1000};
  bool logStats = true;              ///< one spdlog line per stats interval
  /// Adds what the server does not know itself to each Stats message (e.g. the publisher's
  /// refused CURVE clients and subscriptions); unset: nothing.
  std::function<void(wire::StatsData&)> statsExtra;
  /// The environment image on topicForBackdrop at most this often, Hz (0: none; serve allows
  /// up to 2), computed only while the sink takes it.
  double backdropHz = 0.0;
};

/// What the loop did.
struct StreamServerSummary {
  std::uint64_t frames = 0;  ///< frames written
  bool stoppedBySignal = false;
  std::string sourceError;   ///< the pipeline's final error (empty for a normal end)
};

class StreamServer {
 public:
  using Idle = std::function<void(std::chrono::milliseconds)>;
  /// `pipeline` and `sink` must outlive the server. `idle(wait)` is called while pacing; unset:
  /// the thread sleeps.
  StreamServer(capture::CapturePipeline& pipeline, wire::MessageSink& sink,
               StreamServerOptions options, Idle idle = {});

  /// Runs until the source ends, options.frames are written, or `stop` becomes true.
  Result<StreamServerSummary> run(const std::atomic<bool>& stop);
  /// One frame: capture, process, write. False when the source ended (see run()).
  Result<bool> step();

  const FrameProcessor& processor() const { return processor_; }
  const wire::StreamWriter& writer() const { return writer_; }
  /// The single-channel check of the frames so far (framesSeen(): the count Stats carries).
  const SingleChannelMonitor& channelCheck() const { return channelCheck_; }

 private:
  using Clock = std::chrono::steady_clock;
  /// The processing half of a frame: channel check, processor, writer, the stage times.
  /// captureStart / captureEnd: around the pipeline's next() for this frame; skipped: the
  /// pipeline's skipped frames then.
  Status publish(const capture::CapturedFrame& frame, Clock::time_point captureStart,
                 Clock::time_point captureEnd, std::uint64_t skipped);
  Result<StreamServerSummary> runPipelined(const std::atomic<bool>& stop);
  void writeStats(Clock::time_point now);
  void checkChannels(const capture::CapturedFrame& frame);

  capture::CapturePipeline& pipeline_;
  StreamServerOptions options_;
  Idle idle_;
  FrameProcessor processor_;
  wire::StreamWriter writer_;
  capture::CapturedFrame captured_;
  SingleChannelMonitor channelCheck_;
  // Per level: whether the sink takes it this frame (FrameProcessor::setDemand).
  std::unique_ptr<bool[]> wantLevels_;
  // Per-frame stage times of the current stats window, µs.
  std::vector<double> capture_, sample_, filter_, cells_, write_, frame_, backdrop_;
  // When the last environment image was written (unset: none since it was last taken).
  std::optional<Clock::time_point> lastBackdrop_;
  // Publish time minus capture time of the window's frames (capture times on the host clock), µs.
  std::vector<double> latency_;
  std::uint64_t skipped_ = 0;    ///< the pipeline's skipped frames at the last frame
  std::chrono::steady_clock::time_point windowStart_;
  std::uint64_t windowFrames_ = 0;
};

}  // namespace ls::stream
