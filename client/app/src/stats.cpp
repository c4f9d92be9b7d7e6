#include "ls/client/stats.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>

#include <nlohmann/json.hpp>

#include "ls/core/stats.h"

namespace ls::client {

namespace {

// The summaries' percentiles: nearest rank over the finite values (ls/core/stats.h).
using ls::percentile;

nlohmann::json orNull(std::optional<double> v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json summary(const std::vector<double>& v) {
  nlohmann::json j;
  j["last"] = v.empty() ? nlohmann::json(nullptr) : nlohmann::json(v.back());
  j["min"] = v.empty() ? nlohmann::json(nullptr) : nlohmann::json(*std::min_element(v.begin(), v.end()));
  j["max"] = v.empty() ? nlohmann::json(nullptr) : nlohmann::json(*std::max_element(v.begin(), v.end()));
  j["median"] = orNull(percentile(v, 50));
  return j;
}

}  // namespace

std::string statsToJson(const ClientStats& s) {
  nlohmann::json j;
  j["frames"] = s.frames;
  j["seconds"] = s.seconds;
  j["fps"] = s.fps();
  j["frame_ms"] = {{"median", orNull(percentile(s.frameMs, 50))},
                   {"p99", orNull(percentile(s.frameMs, 99))},
                   {"clock", s.frameClock},
                   {"gpu_frames", s.gpuTimedFrames}};
  j["lights"] = summary(s.lightsUsed);
  j["shadow_maps"] = summary(s.shadowsUsed);
  j["stream_lights"] = s.streamLights;
  j["layers_subscribed"] = s.layersSubscribed;
  j["level_subscribed"] = s.levelSubscribed;
  j["budget_choice"] = s.budgetChoice;
  j["bytes"] = s.bytes;
  j["bytes_per_second"] = s.bytesPerSecond;
  j["backdrop"] = {{"images", s.backdropImages},
                   {"bytes", s.backdropBytes},
                   {"bytes_per_second", s.backdropBytesPerSecond}};
  if (s.source == "stream") {
    const std::vector<double>& l = s.latencyFromPublish ? s.publishLatencyMs : s.latencyMs;
    j["latency_ms"] = {{"samples", l.size()},
                       {"p50", orNull(percentile(l, 50))},
                       {"p99", orNull(percentile(l, 99))},
                       {"from", s.latencyFromPublish ? "publish" : "capture"}};
  } else {
    j["latency_ms"] = nullptr;
  }
  j["gl_errors"] = s.glErrors;
  nlohmann::json rejected = {{"total", s.rejectedTotal}};
  for (const auto& [reason, n] : s.rejected) rejected[reason] = n;
  j["rejected"] = rejected;
  j["zmq_malformed"] = s.zmqMalformed;
  j["frames_not_shown"] = s.framesNotShown;
  j["skipped_by_renderer"] = s.skippedByRenderer;
  j["lost_frames"] = s.lostFrames;
  j["segments"] = s.segments;
  j["server_silences"] = s.serverSilences;
  j["nan_frames_refused"] = s.nonFiniteRefused;
  nlohmann::json trace = nlohmann::json::array();
  for (const BudgetTraceEntry& e : s.budgetTrace) trace.push_back({e.frame, e.lights, e.shadows});
  nlohmann::json windows = nlohmann::json::array();
  for (const BudgetWindowEntry& w : s.budgetWindows) {
    windows.push_back({w.frame, w.lights, w.shadows, w.medianMs});
  }
  nlohmann::json levelTrace = nlohmann::json::array();
  for (const LevelTraceEntry& e : s.levelTrace) {
    levelTrace.push_back({{"frame", e.frame},
                          {"level", e.level},
                          {"lights", e.lights},
                          {"shadows", e.shadows},
                          {"why", e.why}});
  }
  nlohmann::json switches = nlohmann::json::array();
  for (const LevelSwitchEntry& e : s.levelSwitches) {
    switches.push_back({{"asked_frame", e.askedFrame},
                        {"shown_frame", e.shownFrame},
                        {"from", e.from},
                        {"to", e.to},
                        {"last_old_sequence", e.lastOldSequence},
                        {"first_new_sequence", e.firstNewSequence}});
  }
  j["budget"] = {{"target_ms", s.budgetTargetMs},
                 {"changes", s.budgetChanges},
                 {"trace", trace},
                 {"windows", windows},
                 {"levels",
                  {{"active", s.levelMode},
                   {"ladder", s.levelLadder},
                   {"shadow_ladder", s.shadowLadder},
                   {"trace", levelTrace},
                   {"switches", switches}}}};
  j["shadow_updates"] = {{"budget", s.shadowUpdateBudget},
                         {"redrawn_total", std::accumulate(s.shadowRedrawn.begin(), s.shadowRedrawn.end(), 0.0)},
                         {"redrawn_per_frame", summary(s.shadowRedrawn)},
                         {"stale_frames_max", s.shadowStaleFramesMax},
                         {"prepared_frames", s.preparedFrames}};
  nlohmann::json passes = nlohmann::json::object();
  for (std::size_t k = 0; k < s.passNames.size(); ++k) {
    std::vector<double> gpu;
    if (k < s.passGpuMs.size()) {
      for (double g : s.passGpuMs[k]) {
        if (g >= 0.0) gpu.push_back(g);
      }
    }
    passes[s.passNames[k]] = {
        {"cpu_median", k < s.passCpuMs.size() ? orNull(percentile(s.passCpuMs[k], 50)) : nlohmann::json(nullptr)},
        {"gpu_median", orNull(percentile(gpu, 50))}};
  }
  j["passes_ms"] = passes;
  j["renderer"] = s.renderer;
  j["source"] = s.source;
  j["tonemap"] = s.toneMap;
  return j.dump(2) + "\n";
}

Status writeStatsJson(const std::filesystem::path& path, const ClientStats& stats) {
  const std::string text = statsToJson(stats);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return Error{path.string() + ": cannot write: " + std::strerror(errno)};
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) return Error{path.string() + ": write failed"};
  return {};
}

}  // namespace ls::client
