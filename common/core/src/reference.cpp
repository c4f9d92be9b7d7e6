#include "ls/core/reference.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <glm/geometric.hpp>

#include "ls/core/mapping.h"
#include "ls/core/sanitize.h"
#include "sphere_rect.h"

namespace ls {
namespace {

// Geometry of a W x H PolarMap: cell boundaries and the radiance per cell (sanitised, double).
struct Grid {
  int w = 0, h = 0;
  double dPhi = 0.0, dTheta = 0.0;
  std::vector<double> sinT, cosT;  // H + 1 theta boundaries
  std::vector<glm::dvec3> radiance;

  explicit Grid(const PolarMap& map) : w(map.width), h(map.height) {
    if (w <= 0 || h <= 0) {
      w = h = 0;
      return;
    }
    dPhi = kTwoPi / w;
    dTheta = kHalfPi / h;
    for (int i = 0; i <= h; ++i) {
      sinT.push_back(std::sin(theta(i)));
      cosT.push_back(std::cos(theta(i)));
    }
    radiance.resize(map.cellCount());
    for (std::size_t c = 0; c < map.cellCount(); ++c) {
      for (int k = 0; k < 3; ++k) {
        const double v = static_cast<double>(map.rgb[3 * c + static_cast<std::size_t>(k)]);
        radiance[c][k] = sanitizeRadiance(v);
      }
    }
  }
  double theta(int i) const { return i == h ? kHalfPi : i * dTheta; }
  const glm::dvec3& L(int j, int i) const {
    return radiance[static_cast<std::size_t>(i) * static_cast<std::size_t>(w) +
                    static_cast<std::size_t>(j)];
  }
};

// The set {w : a.w > k} for a unit axis a, in coordinates about a's azimuth:
// a.w = rho sin(t) cos(u) + az cos(t) with u = phi - phiA. Irradiance uses k = 0 (the
// hemisphere the normal faces), the shadow the cone k = cos(half-angle).
struct Cap {
  double rho = 0.0, az = 1.0, phiA = 0.0, k = 0.0;
  Cap(const glm::dvec3& a, double threshold)
      : rho(std::hypot(a.x, a.y)), az(a.z), phiA(std::atan2(a.y, a.x)), k(threshold) {}
};

// At zenith angle t the set is |u| < acos(c(t)), c(t) = (k - az cos t)/(rho sin t); this is
// c clamped to [-1, 1] (1: empty, -1: the whole circle).
double arcCosine(const Cap& cap, double s, double c) {
  const double t = cap.rho * s, num = cap.k - cap.az * c;
  if (num >= t) return 1.0;
  if (num <= -t) return -1.0;
  return num / t;
}

// Half-widths of the arc over a row [t0, t1]: |u| < in for every t of the row, |u| > out for
// none. c(t) has one stationary point, at cos t = az / k, so its extremes over the row are at
// the ends or there.
struct RowArc {
  double in = 0.0, out = 0.0;
};
RowArc rowArc(const Cap& cap, double s0, double c0, double s1, double c1) {
  double lo = arcCosine(cap, s1, c1), hi = lo;
  auto include = [&](double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  };
  if (s0 > 0.0) {
    include(arcCosine(cap, s0, c0));
  } else {
    // At the pole c(t) -> +-infinity with the sign of k - az; undetermined when it is ~0.
    const double num = cap.k - cap.az * c0;
    if (num > 1e-12) {
      include(1.0);
    } else if (num < -1e-12) {
      include(-1.0);
    } else {
      include(-1.0);
      include(1.0);
    }
  }
  if (cap.k != 0.0) {
    const double cs = cap.az / cap.k;
    if (cs < c0 && cs > c1) include(arcCosine(cap, std::sqrt(std::max(0.0, 1.0 - cs * cs)), cs));
  }
  return {std::acos(hi), std::acos(lo)};
}

// Gauss-Legendre, 5 nodes on [-1, 1].
constexpr std::array<double, 5> kGaussX{0.0, -0.5384693101056831, 0.5384693101056831,
                                        -0.9061798459386640, 0.9061798459386640};
constexpr std::array<double, 5> kGaussW{0.5688888888888889, 0.4786286704993665,
                                        0.4786286704993665, 0.2369268850561891,
                                        0.2369268850561891};
// Gauss-Legendre, 3 nodes: 0 and +-sqrt(3/5), weights 8/9 and 5/9.
constexpr double kGauss3X1 = 0.7745966692414834;
constexpr double kGauss3W0 = 8.0 / 9.0, kGauss3W1 = 5.0 / 9.0;

int floorInt(double x) { return static_cast<int>(std::floor(x)); }
int ceilInt(double x) { return static_cast<int>(std::ceil(x)); }

// Longest theta piece one Gauss-Legendre rule covers (radians), and the most bisections of a
// piece between two square-root singularities.
constexpr double kMaxPiece = 0.02;
constexpr int kMaxDepth = 8;
// Pieces closer than this many of their lengths to a square-root singularity are integrated in
// the square root of the distance to it.
constexpr double kNearSingular = 2.0;
// Pieces farther than this many lengths from every singularity use 3 Gauss nodes, not 5.
constexpr double kFarSingular = 8.0;

enum class Weight {
  kAxisCosine,  // a.w, the cap's own axis (irradiance: the normal, k = 0)
  kZenith,      // cos(theta) (the shadow's +z receiver)
};

// Integral over the cell u in [u0, u1], t in [t0, t1] of weight(w) over the part inside the cap.
// Per t, the integral over u is analytic on the arc; over t it is Gauss-Legendre on the pieces
// between the t where the cap's boundary meets the cell's sides (u0, u1) or the arc becomes
// empty or full (c(t) = +-1), so each piece is smooth; next to the latter (a square-root
// singularity of the arc's width, inside or just outside the cell) the rule runs in the square
// root of the distance to it, where the integrand is analytic again.
template <Weight kW>
double cellIntegral(const Cap& cap, double u0, double u1, double t0, double t1) {
  std::array<double, 12> cuts{};
  int nc = 0;
  cuts[static_cast<std::size_t>(nc++)] = t0;
  // Roots in (t0, t1) of a sin t + az cos t = k, i.e. r cos(t - beta) = k. For a = +-rho the
  // roots are where the arc vanishes or closes (acos at +-1, a square-root singularity): their
  // distance from the cell decides whether the plain rule is accurate.
  std::array<double, 12> sing{};
  std::size_t ns = 0;
  auto addRoots = [&](double a, bool isSingular) {
    const double r = std::hypot(a, cap.az);
    if (!(r > 0.0) || std::abs(cap.k) > r) return;
    const double beta = std::atan2(a, cap.az), g = std::acos(cap.k / r);
    for (double t : {beta - g, beta + g}) {
      for (double s : {t - kTwoPi, t, t + kTwoPi}) {
        if (s > t0 && s < t1) cuts[static_cast<std::size_t>(nc++)] = s;
        if (isSingular) sing[ns++] = s;
      }
    }
  };
  addRoots(cap.rho * std::cos(u0), false);
  addRoots(cap.rho * std::cos(u1), false);
  addRoots(cap.rho, true);
  addRoots(-cap.rho, true);
  std::sort(cuts.begin(), cuts.begin() + nc);
  cuts[static_cast<std::size_t>(nc++)] = t1;

  // Integral over u of the weight on [u0, u1] intersected with the arc |u| < alpha (mod 2pi).
  // sin(u) at the cell's sides is the same about both arc centres (0 and 2pi).
  const double sinU0 = std::sin(u0), sinU1 = std::sin(u1);
  auto overU = [&](double s, double c, double arcCos) {
    const double alpha = std::acos(arcCos);
    [[maybe_unused]] const double sinAlpha = std::sqrt(std::max(0.0, 1.0 - arcCos * arcCos));
    double sum = 0.0;
    for (double centre : {0.0, kTwoPi}) {
      const bool lowSide = u0 >= centre - alpha, highSide = u1 <= centre + alpha;
      const double a = lowSide ? u0 : centre - alpha, b = highSide ? u1 : centre + alpha;
      if (b <= a) continue;
      if constexpr (kW == Weight::kAxisCosine) {
        // rho sin(t) (sin b - sin a) + az cos(t) (b - a), sin(+-alpha) = +-sqrt(1 - cos^2).
        const double sb = highSide ? sinU1 : sinAlpha, sa = lowSide ? sinU0 : -sinAlpha;
        sum += cap.rho * s * (sb - sa) + cap.az * c * (b - a);
      } else {
        sum += c * (b - a);
      }
    }
    return sum;
  };

  // The integrand of the theta integral at t.
  auto f = [&](double t) {
    const double s = std::sin(t), c = std::cos(t);
    return s * overU(s, c, arcCosine(cap, s, c));
  };
  // Gauss-Legendre, 3 nodes, on [a, b] (pieces far from every singularity).
  auto plain3 = [&](double a, double b) {
    const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
    return half * (kGauss3W0 * f(mid) + kGauss3W1 * (f(mid - half * kGauss3X1) +
                                                      f(mid + half * kGauss3X1)));
  };
  // Gauss-Legendre, 5 nodes, on [a, b].
  auto plain = [&](double a, double b) {
    const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
    double sum = 0.0;
    for (std::size_t g = 0; g < kGaussX.size(); ++g) sum += kGaussW[g] * f(mid + half * kGaussX[g]);
    return half * sum;
  };
  // Gauss-Legendre in v = sqrt(|t - r|) for a square-root singularity at r outside (or at an
  // end of) [a, b]: t = r +- v^2, dt = 2v dv, and the arc width is analytic in v.
  auto towards = [&](double a, double b, double r) {
    const double sign = r <= a ? 1.0 : -1.0;
    const double va = std::sqrt(std::max(0.0, sign * (a - r)));
    const double vb = std::sqrt(std::max(0.0, sign * (b - r)));
    const double mid = 0.5 * (va + vb), half = 0.5 * (vb - va);
    double sum = 0.0;
    for (std::size_t g = 0; g < kGaussX.size(); ++g) {
      const double v = mid + half * kGaussX[g];
      sum += kGaussW[g] * 2.0 * v * f(r + sign * v * v);
    }
    return sign * half * sum;
  };
  // One piece: plain when no singularity lies within kNearSingular of its lengths; towards the
  // one that does; bisected when two do (a tiny cap, or a normal near the pole).
  auto piece = [&](double a, double b, auto&& self, int depth) -> double {
    int near = 0;
    double best = 0.0, bestDist = 1e300;
    for (std::size_t k = 0; k < ns; ++k) {
      const double d = std::max({0.0, a - sing[k], sing[k] - b});
      if (d < bestDist) bestDist = d, best = sing[k];
      if (d <= kNearSingular * (b - a)) ++near;
    }
    if (bestDist > kFarSingular * (b - a)) return plain3(a, b);
    if (near == 0) return plain(a, b);
    if (near == 1 || depth >= kMaxDepth) {
      // A root inside [a, b] cannot happen (pieces are cut there); clamp to the nearer end.
      const double r = best <= a || best >= b ? best : (best - a < b - best ? a : b);
      return towards(a, b, r);
    }
    const double mid = 0.5 * (a + b);
    return self(a, mid, self, depth + 1) + self(mid, b, self, depth + 1);
  };
  double total = 0.0;
  for (int p = 0; p + 1 < nc; ++p) {
    const double a0 = cuts[static_cast<std::size_t>(p)], b0 = cuts[static_cast<std::size_t>(p + 1)];
    if (b0 <= a0) continue;
    const int m = std::max(1, ceilInt((b0 - a0) / kMaxPiece));
    const double step = (b0 - a0) / m;
    for (int q = 0; q < m; ++q) {
      const double qa = a0 + q * step, qb = q + 1 == m ? b0 : qa + step;
      total += piece(qa, qb, piece, 0);
    }
  }
  return std::max(0.0, total);
}

// Visits row i of the grid for a cap: inside(kA, kB) for the run of columns k in [kA, kB)
// (unwrapped, possibly past the seam) that lie wholly inside; band(j) for each column the
// boundary may cross. Columns not visited lie wholly outside.
template <class Inside, class Band>
void visitRow(const Grid& g, const Cap& cap, int i, Inside&& inside, Band&& band) {
  const RowArc arc = rowArc(cap, g.sinT[static_cast<std::size_t>(i)],
                            g.cosT[static_cast<std::size_t>(i)],
                            g.sinT[static_cast<std::size_t>(i + 1)],
                            g.cosT[static_cast<std::size_t>(i + 1)]);
  if (arc.in >= kPi) {
    inside(0, g.w);
    return;
  }
  if (arc.out <= 0.0) return;
  constexpr double kEps = 1e-7;  // in cells: widen the bands against rounding
  const double xa = cap.phiA / g.dPhi, ain = arc.in / g.dPhi, aout = arc.out / g.dPhi;
  int kA = ceilInt(xa - ain + kEps), kB = floorInt(xa + ain - kEps);
  if (kB <= kA) kA = kB = floorInt(xa + ain - kEps);
  if (kB > kA) inside(kA, kB);
  // The rest of the circle is [kB, kA + W): the bands on either side of the inside run.
  const int restA = kB, restB = kA + g.w;
  int r0 = std::max(restA, floorInt(xa + ain - kEps)), r1 = std::min(restB, ceilInt(xa + aout + kEps));
  int l0 = std::max(restA, floorInt(xa - aout - kEps) + g.w);
  int l1 = std::min(restB, ceilInt(xa - ain + kEps) + g.w);
  if (l0 < r1) {  // the bands meet behind: one run
    r1 = std::max(r1, l1);
    l0 = l1 = r1;
  }
  auto wrap = [&](int k) { return ((k % g.w) + g.w) % g.w; };
  for (int k = r0; k < r1; ++k) band(wrap(k));
  for (int k = l0; k < l1; ++k) band(wrap(k));
}

// Sum of a row prefix table (W + 1 entries) over unwrapped columns [kA, kB), kB - kA <= W.
template <class T>
T runSum(const T* prefix, int w, int kA, int kB) {
  const int a = ((kA % w) + w) % w, b = a + (kB - kA);
  if (b <= w) return prefix[b] - prefix[a];
  return (prefix[w] - prefix[a]) + prefix[b - w];
}

// Row prefix sums of L * (integral of w dw) per cell: x, y and z components, each rgb.
struct Moments {
  glm::dvec3 x{0.0}, y{0.0}, z{0.0};
  Moments operator-(const Moments& o) const { return {x - o.x, y - o.y, z - o.z}; }
  Moments operator+(const Moments& o) const { return {x + o.x, y + o.y, z + o.z}; }
};

double wrapAngle(double u) {  // into [-pi, pi)
  u = std::fmod(u + kPi, kTwoPi);
  if (u < 0.0) u += kTwoPi;
  return u - kPi;
}

double lum(const glm::dvec3& c) { return luminance(c.x, c.y, c.z); }

}  // namespace

struct IrradianceReference::Impl {
  Grid grid;
  std::vector<Moments> prefix;  // H x (W + 1)
  explicit Impl(const PolarMap& map) : grid(map) {
    const std::size_t stride = static_cast<std::size_t>(grid.w) + 1;
    prefix.assign(stride * static_cast<std::size_t>(grid.h), Moments{});
    // The integral of w dw over a cell is separable: (cos m_j, sin m_j) 2 sin(dphi/2) S_i in x
    // and y (m_j the column's middle azimuth, S_i the row's integral of sin^2), Z_i in z.
    std::vector<double> cosMid, sinMid;
    for (int j = 0; j < grid.w; ++j) {
      cosMid.push_back(std::cos((j + 0.5) * grid.dPhi));
      sinMid.push_back(std::sin((j + 0.5) * grid.dPhi));
    }
    const double h2 = 2.0 * std::sin(0.5 * grid.dPhi);
    for (int i = 0; i < grid.h; ++i) {
      Moments* row = prefix.data() + static_cast<std::size_t>(i) * stride;
      const double t0 = grid.theta(i), t1 = grid.theta(i + 1);
      const double hs = h2 * detail::sinSquaredIntegral(t0, t1);
      const double z = detail::rectCosIntegral(0.0, grid.dPhi, t0, t1);
      for (int j = 0; j < grid.w; ++j) {
        const glm::dvec3& l = grid.L(j, i);
        const double vx = hs * cosMid[static_cast<std::size_t>(j)];
        const double vy = hs * sinMid[static_cast<std::size_t>(j)];
        row[j + 1] = row[j] + Moments{l * vx, l * vy, l * z};
      }
    }
  }
};

IrradianceReference::IrradianceReference(const PolarMap& map)
    : impl_(std::make_shared<const Impl>(map)) {}

glm::dvec3 IrradianceReference::irradiance(const glm::dvec3& normal) const {
  const Grid& g = impl_->grid;
  const double len = glm::length(normal);
  glm::dvec3 e(0.0);
  if (!(len > 0.0) || !std::isfinite(len) || g.w == 0) return e;
  const glm::dvec3 n = normal / len;
  const Cap cap(n, 0.0);
  const std::size_t stride = static_cast<std::size_t>(g.w) + 1;
  for (int i = 0; i < g.h; ++i) {
    const Moments* row = impl_->prefix.data() + static_cast<std::size_t>(i) * stride;
    const double t0 = g.theta(i), t1 = g.theta(i + 1);
    // Wholly lit columns: n . (sum of L * integral of w dw); crossed ones: the cell integral.
    visitRow(
        g, cap, i,
        [&](int kA, int kB) {
          const Moments m = runSum(row, g.w, kA, kB);
          e += n.x * m.x + n.y * m.y + n.z * m.z;
        },
        [&](int j) {
          const double u0 = wrapAngle(j * g.dPhi - cap.phiA);
          e += g.L(j, i) * cellIntegral<Weight::kAxisCosine>(cap, u0, u0 + g.dPhi, t0, t1);
        });
  }
  return glm::max(e, glm::dvec3(0.0));
}

std::vector<glm::dvec3> ShadowScene::points() const {
  std::vector<glm::dvec3> out;
  if (gridSize <= 0) return out;
  out.reserve(static_cast<std::size_t>(gridSize) * static_cast<std::size_t>(gridSize));
  const double step = 2.0 * halfExtent / gridSize;
  for (int y = 0; y < gridSize; ++y) {
    for (int x = 0; x < gridSize; ++x) {
      out.emplace_back(-halfExtent + (x + 0.5) * step, -halfExtent + (y + 0.5) * step, 0.0);
    }
  }
  return out;
}

std::vector<glm::dvec3> shadowReference(const PolarMap& map, const ShadowScene& scene) {
  const Grid g(map);
  const std::vector<glm::dvec3> pts = scene.points();
  std::vector<glm::dvec3> out(pts.size(), glm::dvec3(0.0));
  if (g.w == 0) return out;
  // Row prefix sums of L * integral of cos(theta) dw, and the unoccluded total.
  const std::size_t stride = static_cast<std::size_t>(g.w) + 1;
  std::vector<glm::dvec3> prefix(stride * static_cast<std::size_t>(g.h), glm::dvec3(0.0));
  glm::dvec3 open(0.0);
  for (int i = 0; i < g.h; ++i) {
    glm::dvec3* row = prefix.data() + static_cast<std::size_t>(i) * stride;
    const double z = detail::rectCosIntegral(0.0, g.dPhi, g.theta(i), g.theta(i + 1));
    for (int j = 0; j < g.w; ++j) row[j + 1] = row[j] + g.L(j, i) * z;
    open += row[g.w];
  }
  const double r = scene.sphereRadius;
  for (std::size_t p = 0; p < pts.size(); ++p) {
    const glm::dvec3 toCentre = scene.sphereCentre - pts[p];
    const double dist = glm::length(toCentre);
    if (!(r > 0.0)) {
      out[p] = open;
      continue;
    }
    if (dist <= r) continue;  // inside the sphere: dark
    // Occlusion cone: directions within asin(R/D) of the centre, i.e. d.w > cos(asin(R/D)).
    const double sinHalf = r / dist, cosHalf = std::sqrt((1.0 - sinHalf) * (1.0 + sinHalf));
    const glm::dvec3 d = toCentre / dist;
    const Cap cap(d, cosHalf);
    const double thetaD = std::acos(std::clamp(d.z, -1.0, 1.0)), half = std::asin(sinHalf);
    glm::dvec3 hidden(0.0);
    for (int i = 0; i < g.h; ++i) {
      const double t0 = g.theta(i), t1 = g.theta(i + 1);
      if (t1 < thetaD - half || t0 > thetaD + half) continue;  // the cone misses the row
      const glm::dvec3* row = prefix.data() + static_cast<std::size_t>(i) * stride;
      visitRow(
          g, cap, i, [&](int kA, int kB) { hidden += runSum(row, g.w, kA, kB); },
          [&](int j) {
            const double u0 = wrapAngle(j * g.dPhi - cap.phiA);
            hidden += g.L(j, i) * cellIntegral<Weight::kZenith>(cap, u0, u0 + g.dPhi, t0, t1);
          });
    }
    out[p] = glm::max(open - hidden, glm::dvec3(0.0));
  }
  return out;
}

std::vector<glm::dvec3> shadowEstimate(const LightSet& lights, const ShadowScene& scene) {
  const std::vector<glm::dvec3> pts = scene.points();
  std::vector<glm::dvec3> out(pts.size(), glm::dvec3(0.0));
  const double r2 = scene.sphereRadius * scene.sphereRadius;
  for (std::size_t p = 0; p < pts.size(); ++p) {
    const glm::dvec3 oc = pts[p] - scene.sphereCentre;
    const double c = glm::dot(oc, oc) - r2;
    if (c <= 0.0 && scene.sphereRadius > 0.0) continue;  // inside the sphere: dark
    glm::dvec3 e(0.0);
    for (std::size_t k = 0; k < lights.size(); ++k) {
      const glm::dvec3 d(lights.direction[k]);
      if (d.z <= 0.0) continue;
      // Ray p + t d hits the sphere iff b < 0 and b^2 > c (b = oc . d, d unit).
      const double b = glm::dot(oc, d);
      if (b < 0.0 && b * b > c) continue;
      e += d.z * glm::dvec3(lights.rgb[k]);
    }
    out[p] = e;
  }
  return out;
}

std::vector<glm::dvec3> referenceNormals(std::size_t n) {
  // Spherical Fibonacci: z_i = 1 - (2i + 1)/n, phi_i = 2pi i / golden ratio.
  std::vector<glm::dvec3> out(n);
  const double goldenInv = 0.5 * (std::sqrt(5.0) - 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double di = static_cast<double>(i);
    const double z = 1.0 - (2.0 * di + 1.0) / static_cast<double>(n);
    const double frac = di * goldenInv - std::floor(di * goldenInv);
    const double phi = kTwoPi * frac, s = std::sqrt(std::max(0.0, 1.0 - z * z));
    out[i] = {s * std::cos(phi), s * std::sin(phi), z};
  }
  return out;
}

double relativeRmse(std::span<const glm::dvec3> estimate, std::span<const glm::dvec3> reference) {
  const std::size_t n = std::min(estimate.size(), reference.size());
  if (n == 0) return 0.0;
  double se = 0.0, sr = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double dy = lum(estimate[k]) - lum(reference[k]);
    se += dy * dy;
    sr += lum(reference[k]);
  }
  const double rmse = std::sqrt(se / static_cast<double>(n));
  const double mean = sr / static_cast<double>(n);
  return mean > 0.0 ? rmse / mean : rmse;
}

double diffuseError(const LightSet& lights, const IrradianceReference& ref,
                    std::span<const glm::dvec3> normals) {
  std::vector<glm::dvec3> est, exact;
  est.reserve(normals.size());
  exact.reserve(normals.size());
  for (const glm::dvec3& n : normals) {
    est.push_back(irradiance(lights, n));
    exact.push_back(ref.irradiance(n));
  }
  return relativeRmse(est, exact);
}

}  // namespace ls
