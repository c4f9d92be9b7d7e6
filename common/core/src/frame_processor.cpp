#include "ls/core/frame_processor.h"

#include <algorithm>
#include <chrono>
#include <string>

namespace ls {
namespace {

double usSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

std::string_view weightingName(Weighting w) {
  switch (w) {
    case Weighting::Equal:
      return "equal";
    case Weighting::Cells:
      return "cells";
  }
  return "equal";
}

Result<Weighting> weightingFromName(std::string_view name) {
  if (name == "equal") return Weighting::Equal;
  if (name == "cells") return Weighting::Cells;
  return Error{"unknown weighting '" + std::string(name) + "' (equal, cells)"};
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

FrameProcessor::FrameProcessor(const FrameProcessorOptions& options)
    : options_(options), sampler_(options.sample), filter_(options.filter) {
  for (std::size_t& n : options_.levels) n = std::min(n, options_.sample.count);
  frame_.levels.resize(options_.levels.size());
  if (options_.weighting == Weighting::Cells) {
    levelFilters_.assign(options_.levels.size(), TemporalFilter(options_.filter));
    levelRaw_.resize(options_.levels.size());
    for (std::size_t k = 0; k < options_.levels.size(); ++k) {
      levelRaw_[k].reserve(options_.levels[k]);
    }
  }
  for (std::size_t k = 0; k < options_.levels.size(); ++k) {
    frame_.levels[k].count = options_.levels[k];
    frame_.levels[k].lights.reserve(options_.levels[k]);
  }
}

const FrameLights& FrameProcessor::process(const PolarMap& map, std::uint64_t capture_time_ns) {
  const auto t0 = std::chrono::steady_clock::now();
  sampler_.sample(map, sampled_);
  frame_.sampleUs = usSince(t0);
  frame_.mapPower = sampled_.totalRgb;
  frame_.mapLuminance = sampled_.totalLuminance;
  weightCells(map);
  ++frames_;
  filterAndLevel(capture_time_ns);
  return frame_;
}

const FrameLights& FrameProcessor::hold(std::uint64_t capture_time_ns) {
  frame_.sampleUs = 0.0;
  filterAndLevel(capture_time_ns);
  return frame_;
}

void FrameProcessor::reset() {
  filter_.reset();
  for (TemporalFilter& f : levelFilters_) f.reset();
}

void FrameProcessor::weightCells(const PolarMap& map) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!sh_ || sh_->width() != map.width || sh_->height() != map.height) {
    sh_.emplace(map.width, map.height);
  }
  sh_->project(map, frame_.sh);
  if (options_.weighting == Weighting::Cells) {
    if (!cells_ || cells_->width() != map.width || cells_->height() != map.height) {
      cells_.emplace(map.width, map.height, options_.cells);
    }
    const std::vector<glm::vec3>& positions = sampled_.lights.direction;
    for (std::size_t k = 0; k < levelRaw_.size(); ++k) {
      const std::size_t m = std::min(options_.levels[k], positions.size());
      cells_->weight(map, std::span(positions).first(m), levelRaw_[k]);
    }
  }
  frame_.cellsUs = usSince(t0);
}

void FrameProcessor::filterAndLevel(std::uint64_t capture_time_ns) {
  const auto t0 = std::chrono::steady_clock::now();
  frame_.captureTimeNs = capture_time_ns;
  // The filter smooths the power the lights carry, so a steady scene keeps its colours.
  filter_.process(sampled_.lights, sampled_.lights.totalRgb(), capture_time_ns, frame_.lights);
  frame_.filter = filter_.lastFrame();
  const std::size_t n = frame_.lights.size();
  if (options_.weighting == Weighting::Cells) {
    for (std::size_t k = 0; k < frame_.levels.size(); ++k) {
      // The map's exact power is what each level carries and what its filter smooths.
      levelFilters_[k].process(levelRaw_[k], sampled_.totalRgb, capture_time_ns,
                               frame_.levels[k].lights);
    }
    frame_.filterUs = usSince(t0);
    return;
  }
  for (LightLevel& level : frame_.levels) {
    const std::size_t m = std::min(level.count, n);
    LightSet& out = level.lights;
    out.direction.assign(frame_.lights.direction.begin(),
                         frame_.lights.direction.begin() + static_cast<std::ptrdiff_t>(m));
    out.rgb.resize(m);
    const float scale = m > 0 ? static_cast<float>(static_cast<double>(n) / static_cast<double>(m))
                              : 0.0f;
    for (std::size_t i = 0; i < m; ++i) out.rgb[i] = frame_.lights.rgb[i] * scale;
  }
  frame_.filterUs = usSince(t0);
}

}  // namespace ls
