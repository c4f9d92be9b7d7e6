#pragma once
// Procedural environment maps: analytic skies and rooms generated in code, so that the bench
// (issue 11) has more maps than the six bundled ones to choose its defaults on (a tuning half)
// and to confirm them on (a checking half), with the kinds of light the bundled maps have too
// few of: a sun at the horizon, a studio of small softboxes, a room lit by one window, street
// lamps at night, an overcast sky, a high sun.
//
// Every map is a PolarMap of the requested size whose cells hold the cell's mean radiance:
// smooth terms are evaluated at 4 x 4 points per cell, discs and rectangles enter with the
// exact (rectangles) or 8 x 8 supersampled (discs, animation.h addDisc) covered fraction, so a
// source smaller than a cell keeps its power. Deterministic: the same name and size give the
// same map.
#include <optional>
#include <span>
#include <string_view>

#include "ls/core/polar_map.h"

namespace ls {

/// "horizon-sun", "softboxes", "window", "high-sun", "lamps", "overcast".
std::span<const std::string_view> proceduralMapNames();
/// The named map at width x height (each >= 1); nullopt for an unknown name or a size < 1.
std::optional<PolarMap> proceduralMap(std::string_view name, int width = kDefaultPolarWidth,
                                      int height = kDefaultPolarHeight);

/// Adds a rectangle of uniform rgb radiance covering zenith angles [theta0, theta1] and
/// azimuths [phi0, phi1] (radians; phi may run past 2 pi, it wraps) to the map, each cell
/// weighted by its exactly covered fraction of solid angle.
void addPolarRect(PolarMap& map, double theta0, double theta1, double phi0, double phi1,
                  const glm::dvec3& rgb);

}  // namespace ls
