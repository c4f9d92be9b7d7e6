#pragma once
// Mappings between the unit square, the unit disc, the hemisphere, equirectangular pixels and
// PolarMap cells. Every mapping has its inverse and the Jacobian determinant of the forward map.
//
// Conventions (DESIGN.md): right-handed, +z is the zenith, azimuth phi from +x towards +y in
// [0, 2pi), zenith angle theta in [0, pi]. Unit-square points are in [0,1]^2.
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace ls {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kHalfPi = 0.5 * kPi;

/// Spherical angles of a direction.
struct Spherical {
  double phi = 0.0;    ///< azimuth in [0, 2pi), from +x towards +y
  double theta = 0.0;  ///< zenith angle in [0, pi]
};

/// Unit direction of (phi, theta).
glm::dvec3 sphericalToDirection(double phi, double theta);
/// (phi, theta) of a (not necessarily unit, non-zero) direction; phi wrapped into [0, 2pi).
Spherical directionToSpherical(const glm::dvec3& w);

/// Polar form of a disc point: radius r in [0,1], angle alpha in [0, 2pi).
struct DiscPolar {
  double r = 0.0;
  double alpha = 0.0;
};

// --- Shirley-Chiu concentric map: unit square <-> unit disc --------------------------------
/// Square -> disc, area-preserving up to the constant Jacobian |det J| = pi.
DiscPolar squareToConcentricDisc(const glm::dvec2& u);
/// The same point in Cartesian form (x, y) on the unit disc.
glm::dvec2 squareToConcentricDiscXY(const glm::dvec2& u);
/// Disc -> square: the exact inverse of squareToConcentricDisc.
glm::dvec2 concentricDiscToSquare(const DiscPolar& d);
/// |det d(disc)/d(square)| = pi (unit square of area 1 onto the disc of area pi).
inline constexpr double kConcentricJacobian = kPi;

// --- Area-preserving disc <-> hemisphere (s = r^2 = 1 - cos theta) ---------------------------
/// Disc point (r, alpha) -> upper-hemisphere direction with cos theta = 1 - r^2, phi = alpha.
glm::dvec3 discToHemisphere(const DiscPolar& d);
/// Inverse of discToHemisphere, for directions with z >= 0 (z < 0 is clamped to the horizon).
DiscPolar hemisphereToDisc(const glm::dvec3& w);
/// |det d(omega)/d(disc area)| = 2 (solid angle 2pi onto disc area pi).
inline constexpr double kDiscToHemisphereJacobian = 2.0;

/// Square -> hemisphere through both maps above (the plain concentric hemisphere mapping,
/// uniform in solid angle: pdf 1/(2pi)).
glm::dvec3 squareToUniformHemisphere(const glm::dvec2& u);
glm::dvec2 uniformHemisphereToSquare(const glm::dvec3& w);

// --- Equirectangular (lat-long) maps --------------------------------------------------------
/// Continuous pixel coordinates (x in [0,W), y in [0,H)) of a W x H full-sphere map; the centre
/// of pixel (u, v) is (u + 0.5, v + 0.5). phi = 2pi x / W, theta = pi y / H.
glm::dvec3 equirectToDirection(const glm::dvec2& xy, int width, int height);
glm::dvec2 directionToEquirect(const glm::dvec3& w, int width, int height);
/// Solid angle per unit pixel area at xy: (2pi/W)(pi/H) sin(theta).
double equirectJacobian(const glm::dvec2& xy, int width, int height);

// --- PolarMap cells -------------------------------------------------------------------------
/// Continuous cell coordinates (x in [0,W) along phi, y in [0,H) along theta) of a W x H
/// PolarMap covering the upper hemisphere: phi = 2pi x / W, theta = (pi/2) y / H.
glm::dvec3 polarToDirection(const glm::dvec2& xy, int width, int height);
/// Inverse of polarToDirection for z >= 0 (below the horizon is clamped to the last row).
glm::dvec2 directionToPolar(const glm::dvec3& w, int width, int height);
/// Solid angle per unit cell area at xy: (2pi/W)(pi/2H) sin(theta).
double polarJacobian(const glm::dvec2& xy, int width, int height);

/// Integer cell (column j, row i) containing a direction, clamped into the map.
struct Cell {
  int j = 0;  ///< column, along phi
  int i = 0;  ///< row, along theta
};
Cell directionToPolarCell(const glm::dvec3& w, int width, int height);

}  // namespace ls
