#pragma once
// A planar checkerboard seen through a FisheyeLens: the synthetic views that calibration tests
// and the docs use, with the true corner positions.
//
// Board frame: inner corner (i, j) sits at (i s, j s, 0) for i < innerCols, j < innerRows, with
// s the square size; the squares cover [-s, innerCols s] x [-s, innerRows s] and a white margin
// of one square surrounds them. The square holding corner (0, 0) at its bottom-right
// ([-s, 0) x [-s, 0)) is dark. Camera frame as in lens.h; the lens's cameraToWorld is ignored.
#include <cstdint>
#include <optional>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ls/capture/lens.h"

namespace ls::capture {

/// An 8-bit single-channel image, row-major, row 0 at the top.
struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  ///< width * height values
  std::uint8_t at(int x, int y) const {
    return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(x)];
  }
};

struct CheckerboardSpec {
  int innerCols = 9;          ///< inner corners along the board's x (OpenCV's pattern width)
  int innerRows = 6;          ///< inner corners along the board's y
  double squareSize = 0.025;  ///< edge of one square, metres (any unit, used consistently)
};

/// The board's pose: a board point X maps to the camera point R X + t (metres).
struct BoardPose {
  glm::dmat3 rotation{1.0};
  glm::dvec3 translation{0.0, 0.0, 0.4};
};

struct CheckerboardRenderOptions {
  int supersample = 4;            ///< s x s samples per pixel (anti-aliasing), >= 1
  std::uint8_t dark = 30;         ///< dark squares
  std::uint8_t light = 225;       ///< light squares and the margin
  std::uint8_t background = 110;  ///< rays that miss the board, or leave the image circle
  double noiseSigma = 0.0;        ///< Gaussian noise, 8-bit levels
  unsigned seed = 1;              ///< noise seed
};

/// A pose that puts the board's centre at distance `distance` along the camera direction
/// `centreDir`, facing the camera, then turned about its own normal by `spinRad` and leaned
/// about its own x axis by `tiltRad`.
BoardPose boardPoseFacing(const CheckerboardSpec& board, const glm::dvec3& centreDir,
                          double distance, double tiltRad, double spinRad);

/// Renders the board: each pixel is the mean of its sub-pixel samples (ray through the lens,
/// intersected with the board plane). Pixels whose corners and centre see one shade are
/// taken as uniform, so only pixels on an edge are supersampled.
GrayImage renderCheckerboard(const FisheyeLens& lens, const CheckerboardSpec& board,
                             const BoardPose& pose, const CheckerboardRenderOptions& options = {});

/// True pixel positions of the inner corners (row by row, i fastest), in lens.h's pixel
/// convention; nullopt if any corner is behind the lens or outside the image circle.
std::optional<std::vector<glm::dvec2>> checkerboardCorners(const FisheyeLens& lens,
                                                           const CheckerboardSpec& board,
                                                           const BoardPose& pose);

}  // namespace ls::capture
