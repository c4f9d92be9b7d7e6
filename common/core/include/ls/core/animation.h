#pragma once
// Deterministic animations of a PolarMap: the test sequences of the temporal bench and the
// motions of the synthetic camera. Frame t of an animation is a pure function of (base map,
// options, t), so sequences are reproducible and can be generated in any order.
#include <cstdint>
#include <optional>
#include <string_view>

#include <glm/vec3.hpp>

#include "ls/core/names.h"
#include "ls/core/polar_map.h"

namespace ls {

enum class AnimationKind {
  Static,            ///< the map as given
  Rotate,            ///< the map turning about the zenith, rotateDegPerFrame per frame
  PowerFlicker,      ///< total power scaled by 1 + a (-1)^t: +-a at the Nyquist rate
  SensorNoise,       ///< every cell times max(0, 1 + sigma n), n ~ N(0,1), new every frame
  FluorescentBlink,  ///< a lamp on 50 Hz mains (light at 100 Hz) seen at fps (aliased)
  SeamSun,           ///< a small sun moving in azimuth across the phi = 0 seam
  Occluder,          ///< a person-sized dark band crossing the brightest region
};

/// static, rotate, flicker, noise, blink, seam-sun, occluder (names.h).
NameTable<AnimationKind> animationNames();
std::string_view animationName(AnimationKind k);
std::optional<AnimationKind> parseAnimation(std::string_view name);

struct AnimationOptions {
  AnimationKind kind = AnimationKind::Static;
  double fps = 21.0;                ///< frame rate, Hz (FluorescentBlink depends on it)
  double rotateDegPerFrame = 0.5;   ///< Rotate: degrees of azimuth per frame
  double flickerAmplitude = 0.2;    ///< PowerFlicker: relative amplitude a
  double noiseSigma = 0.05;         ///< SensorNoise: relative per-cell standard deviation
  double mainsHz = 50.0;            ///< FluorescentBlink: mains frequency (light at 2x)
  double lampPowerRatio = 1.0;      ///< Blink and SeamSun: source's mean luminous power / map's
  double sunElevationDeg = 30.0;    ///< SeamSun: elevation above the horizon
  double sunStartDeg = -15.0;       ///< SeamSun: azimuth of frame 0 (degrees, may be < 0)
  double sunDegPerFrame = 1.0;      ///< SeamSun: azimuth step per frame
  double sourceRadiusDeg = 2.0;     ///< angular radius of the lamp / sun disc
  double occluderWidthDeg = 15.0;   ///< Occluder: azimuthal width (a person at ~2 m)
  double occluderTopDeg = 50.0;     ///< Occluder: elevation of its top (the horizon is 0)
  double occluderStartDeg = -30.0;  ///< Occluder: start azimuth relative to the brightest cell
  double occluderDegPerFrame = 2.0; ///< Occluder: azimuth step per frame
  double occluderTransmission = 0.05;  ///< Occluder: fraction of radiance passing through it
  std::uint64_t seed = 1;           ///< SensorNoise: the noise stream
};

class Animator {
 public:
  /// The base map is copied. The brightest cell (for the occluder) and the lamp's direction are
  /// chosen once from the base map.
  Animator(const PolarMap& base, const AnimationOptions& options);
  /// Frame t (t >= 0).
  PolarMap frame(std::uint64_t t) const;
  const AnimationOptions& options() const { return options_; }

 private:
  PolarMap base_;
  AnimationOptions options_;
  double baseLuminance_ = 0.0;
  glm::dvec3 brightest_{0.0, 0.0, 1.0};
};

/// Adds a disc of uniform rgb radiance, centre `direction`, angular radius `radius` (rad) to
/// the map; cells partly covered get the covered fraction (supersampled 8 x 8 per cell).
void addDisc(PolarMap& map, const glm::dvec3& direction, double radius, const glm::dvec3& rgb);

/// The map turned by `angle` radians about +z (a direction at phi moves to phi + angle). The
/// shift is area-weighted between neighbouring columns, so total power is preserved exactly.
PolarMap rotateAboutZenith(const PolarMap& map, double angle);

}  // namespace ls
