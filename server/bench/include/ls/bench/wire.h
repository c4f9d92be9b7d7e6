#pragma once
// The wire suite of `bench --report`: real frames (a bundled map rotating, through the
// FrameProcessor the stream server runs) encoded by ls_wire's StreamWriter into a MemorySink,
// and the bytes of every message counted per topic: each progressive layer, the heartbeat after
// every frame and StreamInfo at its cadence. Next to them, what sending the map itself would
// cost: the 360 x 90 RGB PolarMap as float and as half, and the synthetic camera's raw frame.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "ls/core/processing_options.h"

namespace ls::bench {

struct WireBenchOptions {
  std::vector<std::string> maps;     ///< default: the bundled park.exr
  std::size_t lights = 1944;         ///< N of the stream (layers 8, 24, 72, ... up to N)
  std::size_t frames = 42;           ///< frames encoded per map (rotating 0.5 deg per frame)
  std::vector<double> rates{kPaperFps, 30.0, 60.0};  ///< frame rates of the bytes/s columns, Hz
  PolarSize polar = kDefaultPolar;
};

/// One item at one rate. item: "layer" (index k; lights = n_k, the lights a subscriber of
/// layers 0..k gets), "heartbeat", "info", "map-float32", "map-half", "camera-raw".
struct WireRow {
  std::string map;
  std::string item;
  int index = -1;                 ///< layer index (-1 for the others)
  std::size_t lights = 0;         ///< cumulative lights of layers 0..k
  double bytesPerFrame = 0.0;     ///< this message alone, mean over frames (topic + payload)
  /// What a subscriber of layers 0..k receives per frame: those layers + the heartbeat; for
  /// the map rows, the map itself.
  double cumulativeBytesPerFrame = 0.0;
  double hz = 0.0;
  /// cumulativeBytesPerFrame x hz, plus StreamInfo's bytes per second for the layer rows.
  double bytesPerSecond = 0.0;
};

std::vector<WireRow> runWireBench(const WireBenchOptions& options);
/// CSV: map,item,index,lights,bytes_per_frame,cumulative_bytes_per_frame,hz,bytes_per_second,
/// bytes_per_light.
void writeWireCsv(const std::vector<WireRow>& rows, const std::filesystem::path& path);

}  // namespace ls::bench
