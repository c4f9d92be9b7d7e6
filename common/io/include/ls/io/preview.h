#pragma once
// Preview pictures: the captured hemisphere and its lights, for people, not for measurement.
//
// Projection: angular fisheye (equidistant), a square picture of size x size pixels. The
// zenith is at the centre, the distance from the centre is proportional to theta, and the
// horizon (theta = pi/2) is the inscribed circle; outside it the picture is black.
// Orientation: phi = 0 (+x) points to the picture's right and phi grows counter-clockwise as
// the picture is displayed, so +y points up the picture: the hemisphere seen from above, from
// outside. An observer lying on their back with +x to their right sees +y towards their feet
// (phi clockwise); PreviewOptions::viewFromBelow draws that mirror image instead.
#include <cstdint>
#include <filesystem>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ls/core/light_set.h"
#include "ls/core/polar_map.h"
#include "ls/core/result.h"

namespace ls {

struct PreviewOptions {
  int size = 512;              ///< width and height of the picture, pixels, in [8, 16384]
  double key = 0.18;           ///< Reinhard key: the log-average luminance is mapped to this
  double exposureStops = 0.0;  ///< extra exposure on top of the automatic one, in stops
  bool drawLights = true;      ///< green circles at the lights
  double lightRadius = 4.0;    ///< circle radius, pixels at size 512, for a light of mean power
  bool viewFromBelow = false;  ///< mirror top-bottom: phi clockwise, as seen looking up
  /// writePreview: mark the orientation on the picture (drawOrientationLabels).
  bool labels = true;
};

/// An 8-bit sRGB picture, interleaved RGB, row 0 at the top.
struct PreviewPicture {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
  const std::uint8_t* pixel(int x, int y) const {
    return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x);
  }
};

/// Continuous picture coordinates (x right, y down, pixel (u, v) spans [u, u+1) x [v, v+1)) of
/// an upper-hemisphere direction in a size x size preview: centre + (size/2)(theta/(pi/2))
/// (cos phi, -sin phi), or (cos phi, sin phi) when viewFromBelow.
glm::dvec2 previewFromDirection(const glm::dvec3& w, int size, bool viewFromBelow = false);
/// The inverse, for points inside the horizon circle; false outside it (w is left unchanged).
bool directionFromPreview(const glm::dvec2& xy, int size, bool viewFromBelow, glm::dvec3& w);

/// Renders the preview: the map's radiance in the fisheye, tone-mapped (scale L by key / Lavg
/// with Lavg the solid-angle-weighted log-average luminance, Reinhard's Ld = L / (1 + L) on
/// luminance with the colour kept, sRGB encoding), then the lights as anti-aliased green
/// circles whose radius grows with the fourth root of the light's luminance over the mean.
PreviewPicture renderPreview(const PolarMap& map, const LightSet& lights,
                             const PreviewOptions& options = {});

/// Marks the orientation on a rendered preview, so that it can be told from the camera image
/// (of which the default view is the vertical mirror): ticks at the horizon and the text
/// "phi=0" where phi = 0 (+x) meets it, "phi=90" where phi = 90 degrees (+y) does, and in the
/// lower left corner "seen from above" (or "from below" with viewFromBelow). Yellow on a dark
/// outline, scaled with the picture.
void drawOrientationLabels(PreviewPicture& picture, const PreviewOptions& options = {});

/// renderPreview() (and drawOrientationLabels() when options.labels) written as a PNG (the
/// path's extension should be .png).
Status writePreview(const std::filesystem::path& path, const PolarMap& map,
                    const LightSet& lights, const PreviewOptions& options = {});

}  // namespace ls
