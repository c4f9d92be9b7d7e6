#pragma once
// What a run of the render client measured, and its JSON summary (--stats FILE):
//   {"frames", "seconds", "fps", "frame_ms": {"median", "p99", "clock", "gpu_frames"},
//    "lights": {"last", "min", "max", "median"}, "shadow_maps": {...}, "stream_lights",
//    "layers_subscribed", "bytes", "bytes_per_second",
//    "backdrop": {"images", "bytes", "bytes_per_second"} (the environment image's share of bytes),
//    "latency_ms": {"samples", "p50", "p99", "from"} (null without a stream; "from": "capture",
//    or "publish" when the source's capture times are not on its host's clock),
//    "gl_errors", "rejected": {"total", <reason>: n ...}, "zmq_malformed", "frames_not_shown"
//    (= "skipped_by_renderer", arrived whole while the node was busy drawing and replaced by a
//    newer one: not link loss, + "lost_frames", never arrived whole: the link or the server),
//    "segments", "server_silences", "nan_frames_refused", "budget": {"target_ms", "changes",
//    "trace": [[frame, lights, shadows], ...],
//    "windows": [[frame, lights, shadows, median_ms], ...],
//    "levels": {"active", "ladder": [n_k ...], "shadow_ladder": [...], "trace": [{"frame",
//    "level", "lights", "shadows", "why"}, ...], "switches": [{"asked_frame", "shown_frame",
//    "from", "to", "last_old_sequence", "first_new_sequence"}, ...]}},
//    "shadow_updates": {"budget", "redrawn_total", "redrawn_per_frame": {summary},
//    "stale_frames_max", "prepared_frames"}, "passes_ms": {<pass>: {"cpu_median", "gpu_median"}},
//    "renderer", "source", "tonemap"}
// ("shadow_updates": the shadow maps each frame redrew, the most frames a moved map waited for
// the budget, the frames whose light list had to be prepared; "passes_ms": each pass's medians,
// GPU from timestamp queries, null where none was read.)
// budget.levels is the level budget (--frame-ms / --rate on a stream with levels): its trace
// has the start and every decision, its switches every change of the subscription as shown.
// Frame times are the renderer's (GPU timer queries when available and plausible: "clock":
// "gpu", else the CPU time of render() including the log-average read back: "cpu"; "gpu+cpu"
// when some frames had no GPU reading, e.g. the first two). End-to-end latency is capture ->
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

struct BudgetTraceEntry {
  std::uint64_t frame = 0;
  std::size_t lights = 0;
  std::size_t shadows = 0;
};

/// One measured window of the budget controller: the level it was measured at and its median.
struct BudgetWindowEntry {
  std::uint64_t frame = 0;  ///< frames displayed when the window completed
  std::size_t lights = 0;
  std::size_t shadows = 0;
  double medianMs = 0.0;
};

/// One decision of the level budget (--frame-ms / --rate on a stream with levels).
struct LevelTraceEntry {
  std::uint64_t frame = 0;  ///< frames displayed when it was decided
  int level = 0;
  std::size_t lights = 0;
  std::size_t shadows = 0;
  std::string why;
};

/// One change of the subscription as displayed: the first frame of the new level shown.
struct LevelSwitchEntry {
  std::uint64_t askedFrame = 0;  ///< frames displayed when the level was asked for
  std::uint64_t shownFrame = 0;  ///< ... when its first frame was shown (the old one until then)
  int from = -1, to = -1;
  std::uint64_t lastOldSequence = 0, firstNewSequence = 0;  ///< the stream frames either side
};

struct ClientStats {
  std::uint64_t frames = 0;
  double seconds = 0.0;  ///< wall time from the first to the last frame displayed
  std::vector<double> frameMs;
  std::string frameClock = "cpu";  ///< "gpu" (every frame from timer queries), "cpu", "gpu+cpu"
  std::uint64_t gpuTimedFrames = 0;  ///< frames timed by a (plausible) GPU timer query
  std::vector<double> lightsUsed;  ///< per frame
  std::vector<double> shadowsUsed;
  std::size_t streamLights = 0;    ///< lights per frame the stream (or file) delivered, last
  int layersSubscribed = 0;
  int levelSubscribed = -1;  ///< the cell-weighted level taken (-1: layers)
  std::string budgetChoice;  ///< the stream budget's choice and why (StreamClient)
  std::uint64_t bytes = 0;         ///< bytes received (topics + payloads)
  double bytesPerSecond = 0.0;     ///< bytes / receiving time
  std::uint64_t backdropImages = 0;   ///< environment images received (--backdrop)
  std::uint64_t backdropBytes = 0;    ///< their bytes (topic + payload), part of `bytes`
  double backdropBytesPerSecond = 0.0;  ///< backdropBytes / receiving time
  std::vector<double> latencyMs;   ///< capture -> displayed, per displayed stream frame
  /// publish -> displayed, for frames whose capture time is not on the capture host's clock
  std::vector<double> publishLatencyMs;
  bool latencyFromPublish = false;
  std::uint64_t glErrors = 0;
  std::map<std::string, std::uint64_t> rejected;  ///< receiver rejections by reason (non-zero)
  std::uint64_t rejectedTotal = 0;
  std::uint64_t zmqMalformed = 0;  ///< ZeroMQ messages the subscriber could not split
  std::uint64_t framesNotShown = 0;     ///< sequence gaps between the frames displayed
  std::uint64_t skippedByRenderer = 0;  ///< ... of which arrived whole, replaced unseen (busy)
  std::uint64_t lostFrames = 0;      ///< ... of which never arrived whole
  std::uint64_t segments = 0;
  std::uint64_t serverSilences = 0;  ///< times the server went silent
  std::uint64_t nonFiniteRefused = 0;  ///< light frames the client refused (non-finite values)
  double budgetTargetMs = 0.0;
  std::uint64_t budgetChanges = 0;
  std::vector<BudgetTraceEntry> budgetTrace;  ///< the start level and every change
  std::vector<BudgetWindowEntry> budgetWindows;  ///< every measured window (frame-time target set)
  std::size_t shadowUpdateBudget = 0;  ///< maps redrawn per frame at most (0: no limit)
  std::vector<double> shadowRedrawn;   ///< per frame, maps the shadow update drew
  std::uint64_t shadowStaleFramesMax = 0;  ///< the longest a moved map waited (frames)
  std::uint64_t preparedFrames = 0;    ///< frames that ran the prepare pass
  /// Per pass (render::Pass order): CPU ms and GPU ms (negative: no reading) per frame.
  std::vector<std::vector<double>> passCpuMs, passGpuMs;
  std::vector<std::string> passNames;
  bool levelMode = false;  ///< the budget moved the subscription between the stream's levels
  std::vector<std::size_t> levelLadder;   ///< the stream's levels (light counts)
  std::vector<std::size_t> shadowLadder;  ///< the shadow-map counts of the level budget
  std::vector<LevelTraceEntry> levelTrace;
  std::vector<LevelSwitchEntry> levelSwitches;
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
