#include "ls/core/channel_check.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <string>

#include "ls/core/mapping.h"

namespace ls {
namespace {

// A channel value as power counts it: non-finite and negative values are 0.
// (NaN fails both comparisons; written so that the per-cell pass vectorises.)
inline float cleanf(float v) { return (v > 0.0f && v <= FLT_MAX) ? v : 0.0f; }
inline double clean(float v) { return static_cast<double>(cleanf(v)); }

}  // namespace

const char* channelName(int channel) {
  switch (channel) {
    case 0: return "red";
    case 1: return "green";
    case 2: return "blue";
    default: return "?";
  }
}

SingleChannelDetector::SingleChannelDetector(SingleChannelOptions options) : options_(options) {
  regions_.reserve(kMaxSingleChannelRegions);
}

void SingleChannelDetector::resize(int width, int height) {
  width_ = width;
  height_ = height;
  const std::size_t w = static_cast<std::size_t>(width);
  const std::size_t h = static_cast<std::size_t>(height);
  rowSolidAngle_.resize(h);
  sinTheta_.resize(h);
  cosTheta_.resize(h);
  for (int i = 0; i < height; ++i) {
    rowSolidAngle_[static_cast<std::size_t>(i)] = polarCellSolidAngle(i, width, height);
    const double theta = kHalfPi * (i + 0.5) / height;
    sinTheta_[static_cast<std::size_t>(i)] = std::sin(theta);
    cosTheta_[static_cast<std::size_t>(i)] = std::cos(theta);
  }
  cosPhi_.resize(w);
  sinPhi_.resize(w);
  for (int j = 0; j < width; ++j) {
    const double phi = kTwoPi * (j + 0.5) / width;
    cosPhi_[static_cast<std::size_t>(j)] = std::cos(phi);
    sinPhi_[static_cast<std::size_t>(j)] = std::sin(phi);
  }
  brightness_.assign(w * h, 0.0f);
  state_.assign(w * h, 0);
  queue_.reserve(w * h);
}

const std::vector<SingleChannelRegion>& SingleChannelDetector::detect(const PolarMap& map) {
  regions_.clear();
  const int W = map.width;
  const int H = map.height;
  if (W < 1 || H < 1 || map.rgb.size() != 3 * map.cellCount()) return regions_;
  if (W != width_ || H != height_) resize(W, H);

  // Pass 1: every cell's brightness r + g + b (cleaned), the map's r + g + b power.
  double total = 0.0;
  double solidAngle = 0.0;
  for (int i = 0; i < H; ++i) {
    const float* row = map.cell(0, i);
    float* out = brightness_.data() + static_cast<std::size_t>(i) * static_cast<std::size_t>(W);
    float rowSum = 0.0f;  // a row of float sums: relative error ~W eps, far below the rule's
    for (int j = 0; j < W; ++j) {
      const float* c = row + 3 * j;
      const float b = cleanf(c[0]) + cleanf(c[1]) + cleanf(c[2]);
      out[j] = b;
      rowSum += b;
    }
    total += static_cast<double>(rowSum) * rowSolidAngle_[static_cast<std::size_t>(i)];
    solidAngle += W * rowSolidAngle_[static_cast<std::size_t>(i)];
  }
  if (!(total > 0.0) || !std::isfinite(total)) return regions_;
  const float hot = static_cast<float>(options_.hotFactor * total / solidAngle);

  // Pass 2: hot cells.
  const std::size_t n = map.cellCount();
  for (std::size_t k = 0; k < n; ++k) {
    const float b = brightness_[k];
    state_[k] = (b > 0.0f && b >= hot) ? 1 : 0;
  }

  // Every hot region by breadth-first flood fill: its cells are queue_[begin, end). Then its
  // core (cells at coreFraction of its peak or more): power per channel, direction.
  const auto index = [W](int j, int i) {
    return static_cast<std::uint32_t>(i) * static_cast<std::uint32_t>(W) +
           static_cast<std::uint32_t>(j);
  };
  queue_.clear();
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (state_[seed] != 1) continue;
    const std::size_t begin = queue_.size();
    queue_.push_back(static_cast<std::uint32_t>(seed));
    state_[seed] = 2;
    bool poleTaken = false;
    float peak = 0.0f;
    for (std::size_t q = begin; q < queue_.size(); ++q) {
      const std::uint32_t k = queue_[q];
      peak = std::max(peak, brightness_[k]);
      const int i = static_cast<int>(k / static_cast<std::uint32_t>(W));
      const int j = static_cast<int>(k % static_cast<std::uint32_t>(W));
      const auto visit = [&](int jn, int in) {
        if (in < 0 || in >= H) return;
        if (jn < 0) {
          jn += W;
        } else if (jn >= W) {
          jn -= W;
        }
        const std::uint32_t kn = index(jn, in);
        if (state_[kn] == 1) {
          state_[kn] = 2;
          queue_.push_back(kn);
        }
      };
      for (int di = -1; di <= 1; ++di)
        for (int dj = -1; dj <= 1; ++dj)
          if (di != 0 || dj != 0) visit(j + dj, i + di);
      // Row 0 surrounds the zenith: its cells all touch there.
      if (i == 0 && !poleTaken) {
        poleTaken = true;
        for (int jn = 0; jn < W; ++jn) visit(jn, 0);
      }
    }
    const float coreFloor = static_cast<float>(options_.coreFraction) * peak;
    SingleChannelRegion r;
    glm::dvec3 dir(0.0);
    for (std::size_t q = begin; q < queue_.size(); ++q) {
      const std::uint32_t k = queue_[q];
      if (brightness_[k] < coreFloor) continue;
      const std::size_t i = k / static_cast<std::uint32_t>(W);
      const std::size_t j = k % static_cast<std::uint32_t>(W);
      const float* c = map.rgb.data() + 3 * static_cast<std::size_t>(k);
      const double dw = rowSolidAngle_[i];
      const glm::dvec3 p(clean(c[0]) * dw, clean(c[1]) * dw, clean(c[2]) * dw);
      r.power += p;
      dir += (p.x + p.y + p.z) * glm::dvec3(sinTheta_[i] * cosPhi_[j], sinTheta_[i] * sinPhi_[j],
                                            cosTheta_[i]);
      ++r.cells;
    }
    r.regionCells = queue_.size() - begin;
    const double corePower = r.power.x + r.power.y + r.power.z;
    r.powerShare = corePower / total;
    if (!(corePower > 0.0) || r.powerShare < options_.minPowerShare) continue;
    r.channel = (r.power.y > r.power.x) ? 1 : 0;
    if (r.power.z > r.power[r.channel]) r.channel = 2;
    r.channelShare = r.power[r.channel] / corePower;
    if (r.channelShare < options_.channelShare) continue;
    const double len = std::sqrt(dir.x * dir.x + dir.y * dir.y + dir.z * dir.z);
    r.direction = len > 0.0 ? dir / len : glm::dvec3(0.0, 0.0, 1.0);
    if (regions_.size() < kMaxSingleChannelRegions) regions_.push_back(r);
  }
  // Largest first (insertion sort: a handful of regions, no allocation).
  for (std::size_t a = 1; a < regions_.size(); ++a)
    for (std::size_t b = a; b > 0 && regions_[b].powerShare > regions_[b - 1].powerShare; --b)
      std::swap(regions_[b], regions_[b - 1]);
  return regions_;
}

std::vector<SingleChannelRegion> findSingleChannelRegions(const PolarMap& map,
                                                          SingleChannelOptions options) {
  SingleChannelDetector d(options);
  return d.detect(map);
}

SingleChannelMonitor::Event SingleChannelMonitor::update(const PolarMap& map) {
  const bool seen = !detector_.detect(map).empty();
  if (seen) ++framesSeen_;
  const bool was = active_;
  active_ = seen;
  if (seen && !was) return Event::Appeared;
  if (!seen && was) return Event::Cleared;
  return Event::None;
}

std::string SingleChannelMonitor::describe() const {
  const std::vector<SingleChannelRegion>& r = detector_.regions();
  if (r.empty()) return {};
  std::string line = describeSingleChannelRegion(r.front());
  if (r.size() > 1) line += ", and " + std::to_string(r.size() - 1) + " more regions";
  return line;
}

std::string describeSingleChannelRegion(const SingleChannelRegion& r) {
  const Spherical s = directionToSpherical(r.direction);
  char line[320];
  std::snprintf(line, sizeof line,
                "single-channel hot region (clipped or damaged channels?): %s holds %.1f%% of its "
                "core's power, %.1f%% of the map's power, direction phi %.1f deg theta %.1f deg "
                "(x %.3f, y %.3f, z %.3f), %zu cells",
                channelName(r.channel), 100.0 * r.channelShare, 100.0 * r.powerShare,
                s.phi * 180.0 / kPi, s.theta * 180.0 / kPi, r.direction.x, r.direction.y,
                r.direction.z, r.cells);
  return line;
}

}  // namespace ls
