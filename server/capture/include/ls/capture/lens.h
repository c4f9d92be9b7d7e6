#pragma once
// The fisheye lens: Kannala-Brandt (OpenCV's cv::fisheye model) or an ideal equidistant lens,
// with the camera's tilt relative to the zenith. Lens files are OpenCV FileStorage YAML.
//
// Frames: the camera frame is OpenCV's (x right, y down the image, z along the optical axis).
// The world frame is DESIGN.md's (+z zenith). cameraToWorld maps camera directions to world
// directions; identity means the camera looks straight up, image right = +x (phi = 0) and
// image down = +y (phi = 90 degrees).
#include <array>
#include <filesystem>
#include <optional>

#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ls/core/result.h"

namespace ls::capture {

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
};

Result<FisheyeLens> readLens(const std::filesystem::path& path);
Status writeLens(const std::filesystem::path& path, const FisheyeLens& lens);

}  // namespace ls::capture
