#include "ls/core/animation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include <glm/geometric.hpp>

#include "ls/core/mapping.h"

namespace ls {
namespace {

constexpr double kDeg = kPi / 180.0;

constexpr NamedValue<AnimationKind> kNames[] = {
    {"static", AnimationKind::Static},
    {"rotate", AnimationKind::Rotate},
    {"flicker", AnimationKind::PowerFlicker},
    {"noise", AnimationKind::SensorNoise},
    {"blink", AnimationKind::FluorescentBlink},
    {"seam-sun", AnimationKind::SeamSun},
    {"occluder", AnimationKind::Occluder},
};

double cellLuminance(const float* c) { return luminance(c[0], c[1], c[2]); }

// Direction of the cell with the largest luminous power (Y times solid angle).
glm::dvec3 brightestDirection(const PolarMap& map) {
  double best = -1.0;
  glm::dvec3 dir{0.0, 0.0, 1.0};
  for (int i = 0; i < map.height; ++i) {
    const double dw = polarCellSolidAngle(i, map.width, map.height);
    for (int j = 0; j < map.width; ++j) {
      const double p = cellLuminance(map.cell(j, i)) * dw;
      if (p > best) {
        best = p;
        dir = polarToDirection({j + 0.5, i + 0.5}, map.width, map.height);
      }
    }
  }
  return dir;
}

}  // namespace

NameTable<AnimationKind> animationNames() { return kNames; }

std::string_view animationName(AnimationKind k) { return nameOf(animationNames(), k, "static"); }

std::optional<AnimationKind> parseAnimation(std::string_view name) {
  return valueNamed(animationNames(), name);
}

void addDisc(PolarMap& map, const glm::dvec3& direction, double radius, const glm::dvec3& rgb) {
  const glm::dvec3 c = glm::normalize(direction);
  const double cosR = std::cos(radius);
  const Spherical sc = directionToSpherical(c);
  const double rowHeight = kHalfPi / map.height;
  // Rows the disc can touch: theta within [theta_c - r, theta_c + r].
  const int i0 = std::max(0, static_cast<int>(std::floor((sc.theta - radius) / rowHeight)) - 1);
  const int i1 = std::min(map.height - 1, static_cast<int>((sc.theta + radius) / rowHeight) + 1);
  constexpr int kSub = 8;
  // The disc moves each touched cell's mean direction towards the covered part's (the map gets
  // mean directions if it had none: the disc's position inside a cell is what they carry).
  ensureMeanDirections(map);
  const double discY = luminance(rgb.x, rgb.y, rgb.z);
  for (int i = i0; i <= i1; ++i) {
    for (int j = 0; j < map.width; ++j) {
      // Cheap reject with the cell centre: a cell is at most ~one diagonal from its centre.
      const glm::dvec3 centre = polarToDirection({j + 0.5, i + 0.5}, map.width, map.height);
      const double diag = std::hypot(kTwoPi / map.width, rowHeight);
      if (glm::dot(centre, c) < std::cos(std::min(kPi, radius + diag))) continue;
      // Covered fraction of the cell's solid angle, sub-cells weighted by sin theta.
      double covered = 0.0, total = 0.0;
      glm::dvec3 coveredDir(0.0);
      for (int b = 0; b < kSub; ++b) {
        for (int a = 0; a < kSub; ++a) {
          const glm::dvec2 xy{j + (a + 0.5) / kSub, i + (b + 0.5) / kSub};
          const double w = polarJacobian(xy, map.width, map.height);
          total += w;
          const glm::dvec3 d = polarToDirection(xy, map.width, map.height);
          if (glm::dot(d, c) >= cosR) {
            covered += w;
            coveredDir += w * d;
          }
        }
      }
      if (covered <= 0.0) continue;
      const double f = covered / total;
      float* cell = map.cell(j, i);
      const double oldY = std::max(luminance(cell[0], cell[1], cell[2]), 0.0);
      for (int k = 0; k < 3; ++k) cell[k] += static_cast<float>(f * rgb[k]);
      // m = (oldY m_old + f Y_disc m_disc) / (oldY + f Y_disc), per unit solid angle.
      const double addY = std::max(f * discY, 0.0);
      if (oldY + addY > 0.0) {
        float* m = map.meanDirection.data() + (cell - map.rgb.data());
        const glm::dvec3 mOld = cellMeanDirection(map, j, i);
        const glm::dvec3 mNew = (oldY * mOld + addY * (coveredDir / covered)) / (oldY + addY);
        m[0] = static_cast<float>(mNew.x);
        m[1] = static_cast<float>(mNew.y);
        m[2] = static_cast<float>(mNew.z);
      }
    }
  }
}

PolarMap rotateAboutZenith(const PolarMap& map, double angle) {
  PolarMap out(map.width, map.height);
  const int W = map.width;
  // New column j covers old phi range shifted by -angle: offset in columns d = angle W / 2pi.
  double d = std::fmod(angle / kTwoPi * W, static_cast<double>(W));
  if (d < 0.0) d += W;
  const int k = static_cast<int>(std::floor(d));
  const double f = d - k;  // new(j) = (1 - f) old(j - k) + f old(j - k - 1)
  // Mean directions turn with the map and blend by luminance with the same weights.
  const bool carried = map.hasMeanDirections();
  if (carried) out.meanDirection.resize(3 * out.cellCount());
  const double ca = std::cos(angle), sa = std::sin(angle);
  const auto turned = [&](int j, int i) {
    const glm::dvec3 m = cellMeanDirection(map, j, i);
    return glm::dvec3(ca * m.x - sa * m.y, sa * m.x + ca * m.y, m.z);
  };
  for (int i = 0; i < map.height; ++i) {
    for (int j = 0; j < W; ++j) {
      const int ja = ((j - k) % W + W) % W, jb = ((j - k - 1) % W + W) % W;
      const float* a = map.cell(ja, i);
      const float* b = map.cell(jb, i);
      float* o = out.cell(j, i);
      for (int c = 0; c < 3; ++c) {
        o[c] = static_cast<float>((1.0 - f) * a[c] + f * b[c]);
      }
      if (!carried) continue;
      const double ya = (1.0 - f) * std::max(luminance(a[0], a[1], a[2]), 0.0);
      const double yb = f * std::max(luminance(b[0], b[1], b[2]), 0.0);
      const glm::dvec3 m = ya + yb > 0.0 ? (ya * turned(ja, i) + yb * turned(jb, i)) / (ya + yb)
                                         : polarCellMeanDirection(j, i, W, map.height);
      float* om = out.meanDirection.data() + (o - out.rgb.data());
      om[0] = static_cast<float>(m.x);
      om[1] = static_cast<float>(m.y);
      om[2] = static_cast<float>(m.z);
    }
  }
  return out;
}

Animator::Animator(const PolarMap& base, const AnimationOptions& options)
    : base_(base), options_(options) {
  const glm::dvec3 p = totalPower(base_);
  baseLuminance_ = luminance(p.x, p.y, p.z);
  brightest_ = brightestDirection(base_);
}

PolarMap Animator::frame(std::uint64_t t) const {
  const AnimationOptions& o = options_;
  const double td = static_cast<double>(t);
  // A source disc whose luminous power is `power` (radiance times the disc's solid angle).
  auto sourceRadiance = [&](double power) {
    const double solidAngle = kTwoPi * (1.0 - std::cos(o.sourceRadiusDeg * kDeg));
    const double L = power / solidAngle;
    return glm::dvec3(L);  // white: luminance of (L, L, L) is L
  };
  switch (o.kind) {
    case AnimationKind::Static:
      return base_;
    case AnimationKind::Rotate:
      return rotateAboutZenith(base_, td * o.rotateDegPerFrame * kDeg);
    case AnimationKind::PowerFlicker: {
      PolarMap m = base_;
      const float s = static_cast<float>(1.0 + o.flickerAmplitude * ((t % 2 == 0) ? 1.0 : -1.0));
      for (float& v : m.rgb) v *= s;
      return m;
    }
    case AnimationKind::SensorNoise: {
      PolarMap m = base_;
      std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + t);
      std::normal_distribution<double> n(0.0, 1.0);
      for (std::size_t c = 0; c < m.cellCount(); ++c) {
        const double g = std::max(0.0, 1.0 + o.noiseSigma * n(rng));
        for (int k = 0; k < 3; ++k) {
          m.rgb[3 * c + k] = static_cast<float>(m.rgb[3 * c + k] * g);
        }
      }
      return m;
    }
    case AnimationKind::FluorescentBlink: {
      // Light of a tube on mains of frequency f: proportional to sin^2(2 pi f time), mean 1/2;
      // sampled at the frame times t / fps (short exposure).
      PolarMap m = base_;
      const double s = std::sin(kTwoPi * o.mainsHz * td / o.fps);
      const double power = 2.0 * o.lampPowerRatio * baseLuminance_ * s * s;
      // The lamp hangs at 60 degrees elevation, a quarter turn from the brightest region.
      const Spherical b = directionToSpherical(brightest_);
      addDisc(m, sphericalToDirection(b.phi + kHalfPi, 30.0 * kDeg), o.sourceRadiusDeg * kDeg,
              sourceRadiance(power));
      return m;
    }
    case AnimationKind::SeamSun: {
      PolarMap m = base_;
      const double phi = (o.sunStartDeg + td * o.sunDegPerFrame) * kDeg;
      addDisc(m, sphericalToDirection(phi, (90.0 - o.sunElevationDeg) * kDeg),
              o.sourceRadiusDeg * kDeg, sourceRadiance(o.lampPowerRatio * baseLuminance_));
      return m;
    }
    case AnimationKind::Occluder: {
      PolarMap m = base_;
      const Spherical b = directionToSpherical(brightest_);
      const double centre = b.phi + (o.occluderStartDeg + td * o.occluderDegPerFrame) * kDeg;
      const double half = 0.5 * o.occluderWidthDeg * kDeg;
      const double thetaTop = (90.0 - o.occluderTopDeg) * kDeg;
      for (int i = 0; i < m.height; ++i) {
        // Row coverage in theta: the band spans theta in [thetaTop, pi/2].
        const double t0 = kHalfPi * i / m.height, t1 = kHalfPi * (i + 1) / m.height;
        const double rowCover = std::clamp((t1 - std::max(t0, thetaTop)) / (t1 - t0), 0.0, 1.0);
        if (rowCover <= 0.0) continue;
        for (int j = 0; j < m.width; ++j) {
          // Column coverage in phi, distance to the band centre on the circle.
          const double p0 = kTwoPi * j / m.width, p1 = kTwoPi * (j + 1) / m.width;
          const double mid = std::remainder(0.5 * (p0 + p1) - centre, kTwoPi);
          const double halfCell = 0.5 * (p1 - p0);
          const double overlap = std::max(
              0.0, std::min(mid + halfCell, half) - std::max(mid - halfCell, -half));
          const double cover = rowCover * std::min(1.0, overlap / (p1 - p0));
          if (cover <= 0.0) continue;
          const float g = static_cast<float>(1.0 - cover * (1.0 - o.occluderTransmission));
          float* c = m.cell(j, i);
          for (int k = 0; k < 3; ++k) c[k] *= g;
        }
      }
      return m;
    }
  }
  return base_;
}

}  // namespace ls
