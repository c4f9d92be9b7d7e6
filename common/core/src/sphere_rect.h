#pragma once
// Private to ls_core: exact integrals over a (phi, theta) rectangle of the sphere,
// phi in [phi0, phi1], theta in [theta0, theta1], d omega = sin(theta) dtheta dphi.
// The differences are written as products of half-angle sines so that tiny rectangles near the
// zenith keep full relative precision.
#include <cmath>

namespace ls::detail {

/// x - sin x, without cancellation for small x.
inline double xMinusSin(double x) {
  if (std::abs(x) < 1e-2) {
    const double x2 = x * x;
    return x * x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0)));
  }
  return x - std::sin(x);
}

/// Integral of sin^2(theta) dtheta over [t0, t1] = [t/2 - sin(2t)/4]: with D = t1 - t0 and
/// S = t0 + t1 it is (D - sin D)/2 + sin D sin^2(S/2).
inline double sinSquaredIntegral(double t0, double t1) {
  const double d = t1 - t0;
  const double h = std::sin(0.5 * (t0 + t1));
  return 0.5 * xMinusSin(d) + std::sin(d) * h * h;
}

/// Solid angle of the rectangle: (phi1 - phi0)(cos t0 - cos t1).
inline double rectSolidAngle(double p0, double p1, double t0, double t1) {
  return (p1 - p0) * 2.0 * std::sin(0.5 * (t0 + t1)) * std::sin(0.5 * (t1 - t0));
}

/// Integral of cos(theta) d omega = (phi1 - phi0)(sin^2 t1 - sin^2 t0)/2.
inline double rectCosIntegral(double p0, double p1, double t0, double t1) {
  return 0.5 * (p1 - p0) * std::sin(t0 + t1) * std::sin(t1 - t0);
}

}  // namespace ls::detail
