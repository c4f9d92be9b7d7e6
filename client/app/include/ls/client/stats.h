#pragma once
// What a run of the render client measured, and its JSON summary (--stats FILE):
//   {"frames", "seconds", "fps", "frame_ms": {"median", "p99", "clock"},
//    "lights": {"last", "min", "max", "median"}, "shadow_maps": {...}, "stream_lights",
//    "layers_subscribed", "bytes", "bytes_per_second",
//    "latency_ms": {"samples", "p50", "p99"} (null without a stream),
//    "gl_errors", "rejected": {"total", <reason>: n ...}, "zmq_malformed", "missed_frames",
//    "segments", "server_silences", "nan_frames_refused", "budget": {"target_ms", "changes",
//    "trace": [[frame, lights, shadows], ...]}, "renderer", "source", "tonemap"}
// Frame times are the renderer's (GPU timer queries when available: "clock": "gpu", else the
// CPU time of the draw call including glFinish: "cpu"). End-to-end latency is capture ->
// displayed on the capture host's clock (see ClientApp).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ls/core/result.h"

namespace ls::client {

/// p-th percentile (0..100) of `values` by nearest rank on the sorted copy; nullopt when empty.
std::optional<double> percentile(std::vector<double> values, double p);

struct BudgetTraceEntry {
  std::uint64_t frame = 0;
  std::size_t lights = 0;
  std::size_t shadows = 0;
};

struct ClientStats {
  std::uint64_t frames = 0;
  double seconds = 0.0;  ///< wall time from the first to the last frame displayed
  std::vector<double> frameMs;
  std::string frameClock = "cpu";  ///< "gpu" when every frame time came from timer queries
  std::vector<double> lightsUsed;  ///< per frame
  std::vector<double> shadowsUsed;
  std::size_t streamLights = 0;    ///< lights per frame the stream (or file) delivered, last
  int layersSubscribed = 0;
  std::uint64_t bytes = 0;         ///< bytes received (topics + payloads)
  double bytesPerSecond = 0.0;     ///< bytes / receiving time
  std::vector<double> latencyMs;   ///< capture -> displayed, per displayed stream frame
  std::uint64_t glErrors = 0;
  std::map<std::string, std::uint64_t> rejected;  ///< receiver rejections by reason (non-zero)
  std::uint64_t rejectedTotal = 0;
  std::uint64_t zmqMalformed = 0;  ///< ZeroMQ messages the subscriber could not split
  std::uint64_t missedFrames = 0;
  std::uint64_t segments = 0;
  std::uint64_t serverSilences = 0;  ///< times the server went silent
  std::uint64_t nonFiniteRefused = 0;  ///< light frames the client refused (non-finite values)
  double budgetTargetMs = 0.0;
  std::uint64_t budgetChanges = 0;
  std::vector<BudgetTraceEntry> budgetTrace;  ///< the start level and every change
  std::string renderer;
  std::string source;   ///< "stream" or "lights-json"
  std::string toneMap;

  double fps() const {
    return seconds > 0.0 && frames > 1 ? static_cast<double>(frames - 1) / seconds : 0.0;
  }
};

/// The JSON text of the summary (documented above).
std::string statsToJson(const ClientStats& stats);
/// Writes it; an error of one line naming the file.
Status writeStatsJson(const std::filesystem::path& path, const ClientStats& stats);

}  // namespace ls::client
