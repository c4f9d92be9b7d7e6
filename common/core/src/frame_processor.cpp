#include "ls/core/frame_processor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>
#include <string>

namespace ls {
namespace {

double usSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

NameTable<Weighting> weightingNames() {
  static constexpr NamedValue<Weighting> kNames[] = {{"equal", Weighting::Equal},
                                                     {"cells", Weighting::Cells}};
  return kNames;
}

std::string_view weightingName(Weighting w) { return nameOf(weightingNames(), w, "equal"); }

Result<Weighting> weightingFromName(std::string_view name) {
  if (const std::optional<Weighting> w = valueNamed(weightingNames(), name)) return *w;
  return makeError(ErrorCode::kInvalidArgument, "unknown weighting '" + std::string(name) + "' (" +
                                                    joinNames(weightingNames()) + ")");
}

FrameProcessorOptions singleListOptions(FrameProcessorOptions options) {
  options.levels.clear();
  if (options.weighting == Weighting::Cells) options.levels.push_back(options.sample.count);
  return options;
}

const LightSet& singleList(const FrameLights& frame, Weighting weighting) {
  if (weighting == Weighting::Cells && !frame.levels.empty()) return frame.levels.front().lights;
  return frame.lights;
}

std::span<const float> singleListExtent(const FrameLights& frame, Weighting weighting) {
  if (weighting == Weighting::Cells && !frame.levels.empty()) return frame.levels.front().extent;
  return {};
}

namespace {

// The cell levels' sampler: the same method and pattern, as many positions as the largest level.
SampleOptions cellSampleOptions(const FrameProcessorOptions& o) {
  SampleOptions s = o.sample;
  std::size_t largest = 0;
  for (std::size_t n : o.levels) largest = std::max(largest, std::min(n, o.sample.count));
  s.count = largest;
  return s;
}

}  // namespace

FrameProcessor::FrameProcessor(const FrameProcessorOptions& options)
    : options_(options),
      sampler_(options.sample),
      filter_(options.filter),
      cellSampler_(cellSampleOptions(options)) {
  for (std::size_t& n : options_.levels) n = std::min(n, options_.sample.count);
  if (!std::isfinite(options_.cellSampleExponent) || options_.cellSampleExponent <= 0.0 ||
      options_.cellSampleExponent > 1.0) {
    options_.cellSampleExponent = 1.0;
  }
  frame_.levels.resize(options_.levels.size());
  wantLevel_.assign(options_.levels.size(), 1);
  if (options_.weighting == Weighting::Cells) {
    TemporalFilterOptions lo = options_.filter;
    lo.perLightPower = true;  // a cell's power must not follow the noise of the frame
    lo.perLightExtent = true;  // nor its extent (it follows the same cell)
    levelFilters_.assign(options_.levels.size(), TemporalFilter(lo));
    levelRaw_.resize(options_.levels.size());
    levelRawExtent_.resize(options_.levels.size());
    generators_.resize(options_.levels.size());
    for (std::size_t k = 0; k < options_.levels.size(); ++k) {
      generators_[k].reserve(options_.levels[k]);
    }
    for (std::size_t k = 0; k < options_.levels.size(); ++k) {
      levelRaw_[k].reserve(options_.levels[k]);
      levelRawExtent_[k].reserve(options_.levels[k]);
      frame_.levels[k].extent.reserve(options_.levels[k]);
    }
  }
  for (std::size_t k = 0; k < options_.levels.size(); ++k) {
    frame_.levels[k].count = options_.levels[k];
    frame_.levels[k].lights.reserve(options_.levels[k]);
  }
}

void FrameProcessor::setDemand(bool lights, std::span<const bool> levels) {
  wantLights_ = lights;
  for (std::size_t k = 0; k < wantLevel_.size(); ++k)
    wantLevel_[k] = k < levels.size() ? static_cast<char>(levels[k]) : 1;
}

const FrameLights& FrameProcessor::process(const PolarMap& map, std::uint64_t capture_time_ns) {
  const bool cells = options_.weighting == Weighting::Cells;
  bool anyLevel = false;
  for (std::size_t k = 0; k < frame_.levels.size(); ++k) {
    frame_.levels[k].computed = wantLevel_[k] != 0;
    anyLevel = anyLevel || frame_.levels[k].computed;
  }
  // Equal levels are prefixes of the progressive list; cell levels need only the map (and the
  // list's positions when they are not sampled from the tempered map).
  frame_.lightsComputed =
      wantLights_ || (anyLevel && (!cells || options_.cellSampleExponent == 1.0));
  const auto t0 = std::chrono::steady_clock::now();
  if (frame_.lightsComputed) {
    sampler_.sample(map, sampled_);
    frame_.mapPower = sampled_.totalRgb;
    frame_.mapLuminance = sampled_.totalLuminance;
  }
  frame_.sampleUs = usSince(t0);
  const auto t1 = std::chrono::steady_clock::now();
  if (frame_.lightsComputed || anyLevel) {
    if (!sh_ || sh_->width() != map.width || sh_->height() != map.height) {
      sh_.emplace(map.width, map.height);
    }
    sh_->project(map, frame_.sh);
  }
  const double shUs = usSince(t1);
  ++frames_;
  if (frame_.lightsComputed) {
    filterWhole(capture_time_ns);
  } else {
    // The whole list's filter did not run: no reset of it may restart the levels' generators
    // again (a stale historyReset would restart them every frame).
    frame_.filter = TemporalFilterFrame{};
    frame_.filterUs = 0.0;
    frame_.captureTimeNs = capture_time_ns;
  }
  const auto t2 = std::chrono::steady_clock::now();
  weightCells(map);
  frame_.cellsUs = shUs + usSince(t2);
  filterLevels(capture_time_ns);
  return frame_;
}

const FrameLights& FrameProcessor::hold(std::uint64_t capture_time_ns) {
  frame_.sampleUs = 0.0;
  filterWhole(capture_time_ns);
  filterLevels(capture_time_ns);
  return frame_;
}

void FrameProcessor::reset() {
  filter_.reset();
  for (TemporalFilter& f : levelFilters_) f.reset();
}

void FrameProcessor::filterWhole(std::uint64_t capture_time_ns) {
  const auto t0 = std::chrono::steady_clock::now();
  frame_.captureTimeNs = capture_time_ns;
  // The filter smooths the power the lights carry, so a steady scene keeps its colours.
  filter_.process(sampled_.lights, sampled_.lights.totalRgb(), capture_time_ns, frame_.lights);
  frame_.filter = filter_.lastFrame();
  frame_.filterUs = usSince(t0);
}

void FrameProcessor::weightCells(const PolarMap& map) {
  if (options_.weighting != Weighting::Cells) return;
  bool any = false;
  for (std::size_t k = 0; k < levelRaw_.size(); ++k) {
    if (frame_.levels[k].computed) {
      any = true;
    } else if (!levelRaw_[k].direction.empty()) {
      // No longer taken: it starts again when it is (its generators and filter history would be
      // stale by then). Once, when it stops: the empty list marks it.
      levelRaw_[k].direction.clear();
      levelRaw_[k].rgb.clear();
      levelRawExtent_[k].clear();
      levelFilters_[k].reset();
    }
  }
  if (!any) return;
  if (!cells_ || cells_->width() != map.width || cells_->height() != map.height) {
    cells_.emplace(map.width, map.height, options_.cells);
  }
  // The map is read once for every level; its integral is what each level carries (the same
  // whichever lists the frame computes).
  cells_->setMap(map);
  levelPower_ = cells_->mapPower();
  if (!frame_.lightsComputed) {
    frame_.mapPower = cells_->mapPower();
    frame_.mapLuminance = luminance(frame_.mapPower.x, frame_.mapPower.y, frame_.mapPower.z);
  }
  // Generators: at a start, the sampled positions; then per light the newly sampled position
  // where it lies within cellFollowDeg of the light's last generator (the sample moves with the
  // scene), else the light's last unfiltered cell centroid (a Lloyd step: the sample jumped,
  // as inverse-transform samples in dim regions do with noise, and the light stays put).
  const float cosFollow =
      options_.cellFollowDeg >= 180.0
          ? -2.0f  // always
          : static_cast<float>(std::cos(std::max(options_.cellFollowDeg, 0.0) * std::numbers::pi / 180.0));
  // The positions: under the tempered density (cellSampleExponent), or the whole list's own.
  const bool tempered = options_.cellSampleExponent != 1.0 && !levelRaw_.empty();
  if (tempered) {
    temperMap(map, options_.cellSampleExponent, tempered_);
    cellSampler_.sample(tempered_, cellSampled_);
  }
  const std::vector<glm::vec3>& sampled =
      tempered ? cellSampled_.lights.direction : sampled_.lights.direction;
  for (std::size_t k = 0; k < levelRaw_.size(); ++k) {
    if (!frame_.levels[k].computed) continue;
    const std::size_t m = std::min(options_.levels[k], sampled.size());
    std::vector<glm::vec3>& g = generators_[k];
    const bool start = frame_.filter.historyReset || g.size() != m || levelRaw_[k].size() != m;
    if (start) {
      g.assign(sampled.begin(), sampled.begin() + static_cast<std::ptrdiff_t>(m));
    } else {
      const std::vector<glm::vec3>& centroid = levelRaw_[k].direction;
      for (std::size_t i = 0; i < m; ++i) {
        g[i] = glm::dot(sampled[i], g[i]) >= cosFollow ? sampled[i] : centroid[i];
      }
    }
    cells_->weight(g, levelRaw_[k]);
    const std::span<const float> e = cells_->extents();
    levelRawExtent_[k].assign(e.begin(), e.end());
  }
}

void FrameProcessor::filterLevels(std::uint64_t capture_time_ns) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = frame_.lights.size();
  if (options_.weighting == Weighting::Cells) {
    for (std::size_t k = 0; k < frame_.levels.size(); ++k) {
      if (!frame_.levels[k].computed) continue;
      // The map's exact power is what each level carries and what its filter smooths.
      levelFilters_[k].process(levelRaw_[k], levelRawExtent_[k], levelPower_, capture_time_ns,
                               frame_.levels[k].lights, frame_.levels[k].extent);
    }
    frame_.filterUs += usSince(t0);
    return;
  }
  for (LightLevel& level : frame_.levels) {
    if (!level.computed) continue;
    const std::size_t m = std::min(level.count, n);
    LightSet& out = level.lights;
    out.direction.assign(frame_.lights.direction.begin(),
                         frame_.lights.direction.begin() + static_cast<std::ptrdiff_t>(m));
    out.rgb.resize(m);
    const float scale = m > 0 ? static_cast<float>(static_cast<double>(n) / static_cast<double>(m))
                              : 0.0f;
    for (std::size_t i = 0; i < m; ++i) out.rgb[i] = frame_.lights.rgb[i] * scale;
  }
  frame_.filterUs += usSince(t0);
}

}  // namespace ls
