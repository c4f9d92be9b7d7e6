#include "ls/core/cell_weights.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ls {
namespace {

constexpr double kPi = std::numbers::pi;
// Blocks of at most this many fine cells compare each cell with their candidates.
constexpr int kLeafCells = 16;

glm::dvec3 polarDirection(double theta, double phi) {
  const double s = std::sin(theta);
  return {s * std::cos(phi), s * std::sin(phi), std::cos(theta)};
}

double cleanRadiance(float v) {
  return (std::isfinite(v) && v > 0.0f) ? static_cast<double>(v) : 0.0;
}

}  // namespace

std::string_view cellDirectionName(CellDirection d) {
  return d == CellDirection::Sampled ? "sampled" : "centroid";
}

std::optional<CellDirection> parseCellDirection(std::string_view name) {
  if (name == "centroid") return CellDirection::Centroid;
  if (name == "sampled") return CellDirection::Sampled;
  return std::nullopt;
}

CellWeighter::CellWeighter(int width, int height, const CellWeightOptions& options)
    : options_(options) {
  options_.subdivision = std::clamp(options_.subdivision, 1, 8);
  if (width < 1 || height < 1) return;
  width_ = width;
  height_ = height;
  const int s = options_.subdivision;
  fw_ = width * s;
  fh_ = height * s;
  const double dt = 0.5 * kPi / fh_;
  const double dp = 2.0 * kPi / fw_;
  colWidth_ = dp;
  rowOmega_.resize(static_cast<std::size_t>(fh_));
  rowSin2_.resize(static_cast<std::size_t>(fh_));
  rowCosSin_.resize(static_cast<std::size_t>(fh_));
  for (int i = 0; i < fh_; ++i) {
    const double a = i * dt, b = (i + 1) * dt;
    const auto k = static_cast<std::size_t>(i);
    rowOmega_[k] = dp * (std::cos(a) - std::cos(b));
    rowSin2_[k] = 0.5 * (b - a) - 0.25 * (std::sin(2.0 * b) - std::sin(2.0 * a));
    rowCosSin_[k] = 0.25 * (std::cos(2.0 * a) - std::cos(2.0 * b));
  }
  colCos_.resize(static_cast<std::size_t>(fw_));
  colSin_.resize(static_cast<std::size_t>(fw_));
  for (int j = 0; j < fw_; ++j) {
    const double p = j * dp, q = (j + 1) * dp;
    colCos_[static_cast<std::size_t>(j)] = std::sin(q) - std::sin(p);
    colSin_[static_cast<std::size_t>(j)] = std::cos(p) - std::cos(q);
  }
  centre_.resize(static_cast<std::size_t>(fw_) * static_cast<std::size_t>(fh_));
  for (int i = 0; i < fh_; ++i) {
    for (int j = 0; j < fw_; ++j) {
      centre_[static_cast<std::size_t>(i) * static_cast<std::size_t>(fw_) +
              static_cast<std::size_t>(j)] = polarDirection((i + 0.5) * dt, (j + 0.5) * dp);
    }
  }
  labels_.assign(centre_.size(), 0u);
  build(0, fh_, 0, fw_, 0);
}

int CellWeighter::build(int i0, int i1, int j0, int j1, std::size_t depth) {
  const double dt = 0.5 * kPi / fh_;
  const double dp = 2.0 * kPi / fw_;
  depth_ = std::max(depth_, depth);
  const int index = static_cast<int>(nodes_.size());
  Node node{i0, i1, j0, j1, glm::dvec3(0.0), kPi};
  const double ta = i0 * dt, tb = i1 * dt, pa = j0 * dp, pb = j1 * dp;
  node.centre = polarDirection(0.5 * (ta + tb), 0.5 * (pa + pb));
  // Any point (theta, phi) of the block is reached from the centre along the meridian and then
  // the parallel: at most (tb - ta) / 2 + sin(theta) (pb - pa) / 2, and a parallel's arc is never
  // shorter than the great circle.
  if (pb - pa <= kPi) {
    node.rho = 0.5 * (tb - ta) + std::sin(std::min(tb, 0.5 * kPi)) * 0.5 * (pb - pa);
  }
  nodes_.push_back(node);
  const int rows = i1 - i0, cols = j1 - j0;
  if (rows * cols <= kLeafCells) return index;
  const double alongTheta = tb - ta;
  const double alongPhi = std::sin(std::min(tb, 0.5 * kPi)) * (pb - pa);
  const bool splitRows = cols < 2 || (rows >= 2 && alongTheta >= alongPhi);
  int left = 0, right = 0;
  if (splitRows) {
    const int m = i0 + rows / 2;
    left = build(i0, m, j0, j1, depth + 1);
    right = build(m, i1, j0, j1, depth + 1);
  } else {
    const int m = j0 + cols / 2;
    left = build(i0, i1, j0, m, depth + 1);
    right = build(i0, i1, m, j1, depth + 1);
  }
  nodes_[static_cast<std::size_t>(index)].left = left;
  nodes_[static_cast<std::size_t>(index)].right = right;
  return index;
}

void CellWeighter::search(int ni, std::size_t depth, std::size_t count) {
  const Node& nd = nodes_[static_cast<std::size_t>(ni)];
  const std::uint32_t* in = cand_[depth].data();
  std::uint32_t* keep = cand_[depth + 1].data();
  std::size_t kept = 0;
  if (nd.rho >= kPi) {
    std::copy(in, in + count, keep);
    kept = count;
  } else {
    double best = -2.0;
    const glm::dvec3 c = nd.centre;
    for (std::size_t k = 0; k < count; ++k) {
      const glm::dvec3& d = dir_[in[k]];
      const double v = d.x * c.x + d.y * c.y + d.z * c.z;
      dot_[k] = v;
      best = std::max(best, v);
    }
    dots_ += count;
    const double limit = std::acos(std::clamp(best, -1.0, 1.0)) + 2.0 * nd.rho + 1e-9;
    if (limit >= kPi) {
      std::copy(in, in + count, keep);
      kept = count;
    } else {
      const double cosLimit = std::cos(limit);
      for (std::size_t k = 0; k < count; ++k) {
        if (dot_[k] >= cosLimit) keep[kept++] = in[k];
      }
    }
  }
  const auto fw = static_cast<std::size_t>(fw_);
  if (kept == 1) {
    for (int i = nd.i0; i < nd.i1; ++i) {
      std::uint32_t* row = labels_.data() + static_cast<std::size_t>(i) * fw;
      std::fill(row + nd.j0, row + nd.j1, keep[0]);
    }
    return;
  }
  if (nd.left < 0) {
    for (int i = nd.i0; i < nd.i1; ++i) {
      for (int j = nd.j0; j < nd.j1; ++j) {
        const std::size_t cell = static_cast<std::size_t>(i) * fw + static_cast<std::size_t>(j);
        const glm::dvec3 c = centre_[cell];
        double best = -2.0;
        std::uint32_t label = keep[0];
        for (std::size_t k = 0; k < kept; ++k) {
          const glm::dvec3& d = dir_[keep[k]];
          const double v = d.x * c.x + d.y * c.y + d.z * c.z;
          if (v > best) {
            best = v;
            label = keep[k];
          }
        }
        labels_[cell] = label;
      }
    }
    dots_ += kept * static_cast<std::size_t>((nd.i1 - nd.i0) * (nd.j1 - nd.j0));
    return;
  }
  search(nd.left, depth + 1, kept);
  search(nd.right, depth + 1, kept);
}

void CellWeighter::weight(const PolarMap& map, std::span<const glm::vec3> directions,
                          LightSet& out) {
  const std::size_t n = directions.size();
  out.direction.resize(n);
  out.rgb.resize(n);
  power_.assign(n, glm::dvec3(0.0));
  moment_.assign(n, glm::dvec3(0.0));
  dots_ = 0;
  if (n == 0) return;
  dir_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const glm::dvec3 d(directions[k]);
    const double len = std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    dir_[k] = (std::isfinite(len) && len > 1e-12) ? d / len : glm::dvec3(0.0, 0.0, 1.0);
  }
  const bool usable = fw_ > 0 && map.width == width_ && map.height == height_ &&
                      map.rgb.size() == 3 * map.cellCount();
  if (usable) {
    if (cand_.size() < depth_ + 2) cand_.resize(depth_ + 2);
    for (auto& c : cand_) {
      if (c.size() < n) c.resize(n);
    }
    if (dot_.size() < n) dot_.resize(n);
    for (std::size_t k = 0; k < n; ++k) cand_[0][k] = static_cast<std::uint32_t>(k);
    search(0, 0, n);

    const int s = options_.subdivision;
    const auto fw = static_cast<std::size_t>(fw_);
    // The map's own mean directions (a source smaller than a cell keeps its position), else the
    // exact integral of w dw over each (sub-)cell.
    const float* carried = map.hasMeanDirections() ? map.meanDirection.data() : nullptr;
    for (int i = 0; i < fh_; ++i) {
      const auto ri = static_cast<std::size_t>(i);
      const double omega = rowOmega_[ri];
      const double sin2 = rowSin2_[ri], cosSin = rowCosSin_[ri] * colWidth_;
      const std::uint32_t* row = labels_.data() + ri * fw;
      for (int j = 0; j < fw_; ++j) {
        const float* px = map.cell(j / s, i / s);
        const glm::dvec3 l(cleanRadiance(px[0]), cleanRadiance(px[1]), cleanRadiance(px[2]));
        const std::uint32_t k = row[j];
        power_[k] += l * omega;
        const double y = luminance(l.x, l.y, l.z);
        const auto cj = static_cast<std::size_t>(j);
        const float* m = carried ? carried + (px - map.rgb.data()) : nullptr;
        if (m && std::isfinite(m[0]) && std::isfinite(m[1]) && std::isfinite(m[2])) {
          moment_[k] += (y * omega) * glm::dvec3(m[0], m[1], m[2]);
        } else {
          moment_[k] += y * glm::dvec3(sin2 * colCos_[cj], sin2 * colSin_[cj], cosSin);
        }
      }
    }
  }
  // Float rgb with the rounding remainder carried forward in index order.
  glm::dvec3 carry(0.0);
  for (std::size_t k = 0; k < n; ++k) {
    for (int c = 0; c < 3; ++c) {
      if (power_[k][c] <= 0.0) {  // a dark cell's light stays black
        out.rgb[k][c] = 0.0f;
        continue;
      }
      const double v = std::max(power_[k][c] + carry[c], 0.0);
      const float f = static_cast<float>(v);
      out.rgb[k][c] = f;
      carry[c] = power_[k][c] + carry[c] - static_cast<double>(f);
    }
    const glm::dvec3& m = moment_[k];
    const double len = std::sqrt(m.x * m.x + m.y * m.y + m.z * m.z);
    if (options_.direction == CellDirection::Centroid && len > 0.0 && std::isfinite(len)) {
      out.direction[k] = glm::vec3(m / len);
    } else {
      out.direction[k] = glm::vec3(dir_[k]);
    }
  }
}

LightSet CellWeighter::weight(const PolarMap& map, std::span<const glm::vec3> directions) {
  LightSet out;
  weight(map, directions, out);
  return out;
}

}  // namespace ls
