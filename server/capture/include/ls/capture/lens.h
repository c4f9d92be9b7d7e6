#pragma once
// The fisheye lens: Kannala-Brandt (OpenCV's cv::fisheye model) or an ideal equidistant lens,
// with the camera's tilt relative to the zenith. Lens files are OpenCV FileStorage YAML.
//
// Frames: the camera frame is OpenCV's (x right, y down the image, z along the optical axis).
// The world frame is DESIGN.md's (+z zenith). cameraToWorld maps camera directions to world
// directions; identity means the camera looks straight up, image right = +x (phi = 0) and
// image down = +y (phi = 90 degrees).
//
// Pixel coordinates here put pixel centres at integer + 0.5 (pixel (i, j) covers [i, i+1) x
// [j, j+1)). OpenCV puts them at integers, so a lens file's K carries OpenCV's principal point
// cx - 0.5, cy - 0.5: K and D in a lens file are exactly what cv::fisheye uses and produces.
//
// YAML fields: model ("kannala_brandt" or "equidistant"), width, height, K (3x3, no skew),
// D (4x1: k1..k4), max_theta_deg (image-circle half-angle, degrees) and camera_to_world (3x3
// rotation; optional on reading, identity when absent).
#include <array>
#include <filesystem>
#include <optional>

#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ls/core/result.h"

namespace ls::capture {

/// OpenCV puts pixel centres at integers, lightstream at integer + 0.5 (add this to go from
/// OpenCV's pixel coordinates to ours).
inline constexpr double kOpenCvPixelOffset = 0.5;

struct FisheyeLens {
  int width = 1024;   ///< sensor width, pixels
  int height = 1024;  ///< sensor height, pixels
  double fx = 0.0, fy = 0.0;  ///< focal lengths, pixels per radian of distorted angle
  double cx = 0.0, cy = 0.0;  ///< principal point, pixels (pixel centres at integer + 0.5)
  std::array<double, 4> k{0.0, 0.0, 0.0, 0.0};  ///< theta_d = theta (1 + k1 t^2 + ... + k4 t^8)
  double maxThetaRad = 1.5707963267948966;      ///< image-circle half-angle (beyond: masked)
  glm::dmat3 cameraToWorld{1.0};                ///< tilt correction, a rotation

  /// An ideal equidistant lens (r = f theta): circle centre and radius in pixels, and its field
  /// of view (full angle, degrees).
  static FisheyeLens equidistant(int width, int height, double cx, double cy, double radiusPx,
                                 double fovDeg);

  /// Pixel position of a world direction; nullopt outside the image circle or behind the lens.
  std::optional<glm::dvec2> project(const glm::dvec3& world) const;
  /// World direction (unit) of a pixel position; nullopt outside the image circle.
  std::optional<glm::dvec3> unproject(const glm::dvec2& pixel) const;

  /// Distorted angle of a ray at angle theta from the optical axis:
  /// theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8).
  double distortTheta(double theta) const;
  /// The inverse on [0, maxThetaRad] (safeguarded Newton); nullopt beyond the image circle.
  std::optional<double> undistortTheta(double thetaD) const;
  /// True when every coefficient is zero (an ideal equidistant lens).
  bool isEquidistant() const;
};

/// Ok, or a one-line reason why the lens cannot be used: non-finite or non-positive focal
/// lengths, a size out of [1, 65536], maxThetaRad out of (0, pi], a theta_d(theta) that is not
/// strictly increasing up to maxThetaRad, a cameraToWorld that is not a rotation.
Status validateLens(const FisheyeLens& lens);

/// The tilt correction from a measured zenith pixel (where the true zenith appears in the
/// image): the smallest rotation that takes that pixel's camera direction to +z, so a camera
/// that leans is levelled while its azimuth reference moves as little as possible. The lens's
/// own cameraToWorld is ignored. Error if the pixel lies outside the image circle.
Result<glm::dmat3> tiltFromZenithPixel(const FisheyeLens& lens, const glm::dvec2& zenithPixel);

/// Reads and validates a lens file; errors name the file and the field.
Result<FisheyeLens> readLens(const std::filesystem::path& path);
/// Writes a valid lens (validateLens first); errors name the file.
Status writeLens(const std::filesystem::path& path, const FisheyeLens& lens);

}  // namespace ls::capture
