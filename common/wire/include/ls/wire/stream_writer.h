#pragma once
// StreamWriter: turns a stream of frames into its messages on a MessageSink. It owns the
// sequence numbers, encodes each frame once into its layer messages (frame.h), writes
// StreamInfo when the stream starts, whenever its description changes and at its cadence
// (late joiners also get it from the publisher's cache), a heartbeat after every frame and
// whenever the caller is idle, and the Stats message. The server, the player and the tests all
// write streams through it, so a recording holds exactly what a subscriber received.
//
// What a frame becomes: its progressive layers (the whole list cut at layerBoundaries(N)), its
// light levels (each of FrameLights::levels, which must be the lists of layerBoundaries(N), as
// one complete message on its level topic), or both; each is encoded once per frame. Layer 0
// and every level message carry the frame's SH ambient (FrameLights::sh).
//
// Allocation: the writer keeps its encoder (FrameEncoder) and messages between frames, so once
// it has written a stream's first frame, writeFrame (layers, levels, StreamInfo at its cadence)
// and heartbeat allocate nothing (tests/wire/stream_writer_alloc_test.cpp); writeStats, about
// once a second, still builds its message. What a sink does with the bytes is the sink's.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ls/core/frame_processor.h"
#include "ls/core/light_set.h"
#include "ls/core/result.h"
#include "ls/core/polar_map.h"
#include "ls/wire/environment.h"
#include "ls/wire/frame.h"
#include "ls/wire/sink.h"

namespace ls::wire {

/// The monotonic clock of the capture host, ns (the schema's clock for publish times).
std::uint64_t monotonicNowNs();
/// Wall clock minus monotonic clock, ns (StreamInfo's wall_clock_offset_ns).
std::uint64_t wallClockOffsetNs();

struct StreamWriterOptions {
  /// The stream's description. streamId, lightCount and layerBoundaries are set by the writer
  /// from `stream` and the frames; wallClockOffsetNs is measured when 0.
  StreamInfoData info;
  /// StreamInfo again after this long (0: only at start and on change).
  std::uint64_t infoIntervalNs = 1'000'000'000;
  LightEncoding encoding = LightEncoding::Auto;
  /// Publish the progressive layers of the whole list (writeFrame from a LightSet always does).
  bool layers = true;
  /// Publish the light levels of FrameLights (levels must be the lists of layerBoundaries(N)).
  bool levels = false;
  /// StreamInfo's level_weighting when levels are published ("cells", "equal").
  std::string levelWeighting = "cells";
  /// Monotonic time source, ns; unset: monotonicNowNs (tests pass a fake clock).
  std::function<std::uint64_t()> clock;
};

/// What the writer has written (messages the sink took, and those it refused).
struct StreamWriterCounters {
  std::uint64_t frames = 0;    ///< frames written (sequence of the next frame)
  std::uint64_t messages = 0;  ///< messages the sink took
  std::uint64_t bytes = 0;     ///< their topic + payload bytes
  std::uint64_t dropped = 0;   ///< messages the sink refused
};

class StreamWriter {
 public:
  /// `sink` must outlive the writer. An invalid stream id is an error at the first write.
  StreamWriter(MessageSink& sink, StreamWriterOptions options);

  /// What the sink takes now (MessageSink::wants): any layer of the stream, and level k. The
  /// stream server asks before each frame and computes only that (FrameProcessor::setDemand).
  bool wantsLayers() const;
  bool wantsLevel(std::size_t k) const;
  /// Writes one frame: its layers (sequence = counters().frames), then a heartbeat, and
  /// StreamInfo first when the stream starts, its light count changed or the interval passed.
  /// An error (too many lights, invalid stream id) writes nothing.
  Status writeFrame(const LightSet& lights, std::uint64_t captureTimeNs);
  /// The same from a FrameProcessor's result: the layers of its whole progressive list and / or
  /// its levels (options.layers, options.levels), with its SH ambient. With levels, the frame's
  /// level counts must be layerBoundaries(frame.lights.size()) (otherwise an error, nothing
  /// written); their estimated errors (levelErrors) go into each level message and StreamInfo.
  /// Only what the frame computed is written (FrameLights::lightsComputed, LightLevel::computed):
  /// a list that stops being computed is forgotten by the sink (MessageSink::forget), and the
  /// level errors are renewed from frames that computed every level.
  Status writeFrame(const FrameLights& frame);
  /// Whether the sink takes the environment image (topicForBackdrop: a subscriber of that
  /// topic, or a recorder).
  bool wantsBackdrop() const;
  /// The environment image of `map` (environment.h: at most 16 KB, the resolution halved
  /// until it fits) as the picture of the next frame to be written (sequence
  /// counters().frames; `captureTimeNs` its capture time): written before that frame, so a
  /// reader has it when the frame arrives. The caller paces it (at most 2 Hz) and asks
  /// wantsBackdrop() first.
  /// An encoding error writes nothing; the result says the resolution and bytes written.
  Result<EncodedEnvironment> writeBackdrop(const PolarMap& map, std::uint64_t captureTimeNs,
                                           const EnvironmentEncodeOptions& options = {});
  /// The stream stops carrying the image for now (no one takes it): the sink forgets its
  /// last value, so a later subscriber is not handed an old picture.
  void forgetBackdrop();
  /// A heartbeat with the last written sequence (call while idle, e.g. once per frame period).
  bool heartbeat();
  /// StreamInfo now (e.g. after setInfo).
  bool writeInfo();
  /// Writes a Stats message; streamId, sequence, publish time, framesPublished, bytesPublished
  /// and messagesDropped are filled in from the writer's counters.
  bool writeStats(StatsData stats);
  /// A new description (filter, fps, source, ...): written with the next frame.
  void setInfo(const StreamInfoData& info);

  const StreamInfoData& info() const { return info_; }
  const StreamWriterCounters& counters() const { return counters_; }
  /// Filter name, fps and delay carried in every frame's layer 0 (set from info and options).
  void setFilterDelayMs(float ms) { filterDelayMs_ = ms; }

 private:
  bool put(std::string_view topic, std::string_view payload, std::uint64_t now);
  Status write(const LightSet& lights, const std::vector<LightLevel>* levels,
               const ShCoefficients* sh, std::uint64_t captureTimeNs, const FrameLights* frame);
  void describeLists(std::size_t n);
  void forgetUntaken(bool layersWritten, const FrameLights* frame);
  std::uint64_t now() const;

  MessageSink& sink_;
  StreamWriterOptions options_;
  StreamInfoData info_;
  std::string infoTopic_, heartbeatTopic_, statsTopic_, backdropTopic_;
  bool backdropLive_ = false;  // an image written since the last forgetBackdrop
  bool infoDue_ = true;
  std::uint64_t lastInfoNs_ = 0;
  float filterDelayMs_ = 0.0f;
  StreamWriterCounters counters_;
  // The topics of the lists of a stream of info_.lightCount lights, and which of them the last
  // frame wrote (a list that stops is forgotten once).
  std::vector<std::string> layerTopics_, levelTopics_;
  std::vector<char> layerLive_, levelLive_;
  // Per-frame storage, reused (no allocation per frame once warmed up)
  FrameEncoder encoder_;
  FrameMeta meta_;
  std::vector<std::size_t> ends_;  // layerBoundaries(endsFor_)
  std::size_t endsFor_ = 0;
  std::vector<EncodedLayer> layerMessages_, levelMessages_;
  std::vector<const LightSet*> levelLists_;
  std::vector<float> levelErrors_;
};

}  // namespace ls::wire
