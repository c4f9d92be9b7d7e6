#include "ls/capture/checkerboard.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

namespace ls::capture {
namespace {

glm::dmat3 axisAngle(const glm::dvec3& axis, double angle) {
  return glm::dmat3(glm::rotate(glm::dmat4(1.0), angle, glm::normalize(axis)));
}

// 0 dark, 1 light (squares and margin), -1 off the board.
int boardShade(const CheckerboardSpec& board, double x, double y) {
  const double s = board.squareSize;
  const double a = std::floor(x / s) + 1.0;  // square column, 0..innerCols on the squares
  const double b = std::floor(y / s) + 1.0;
  if (a < -1.0 || b < -1.0 || a > board.innerCols + 1.0 || b > board.innerRows + 1.0) return -1;
  if (a < 0.0 || b < 0.0 || a > board.innerCols || b > board.innerRows) return 1;  // margin
  const long parity = static_cast<long>(a) + static_cast<long>(b);
  return parity % 2 == 0 ? 0 : 1;
}

}  // namespace

BoardPose boardPoseFacing(const CheckerboardSpec& board, const glm::dvec3& centreDir,
                          double distance, double tiltRad, double spinRad) {
  // Facing frame: board z along the viewing direction c, board x perpendicular to c and image y.
  const glm::dvec3 c = glm::normalize(centreDir);
  const glm::dvec3 ref = std::abs(c.y) < 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
  const glm::dvec3 x = glm::normalize(glm::cross(ref, c));
  const glm::dvec3 y = glm::cross(c, x);
  const glm::dmat3 facing(x, y, c);
  // Spin about the board normal, then lean about the board's x axis.
  const glm::dmat3 r = facing * axisAngle({0, 0, 1}, spinRad) * axisAngle({1, 0, 0}, tiltRad);
  const glm::dvec3 centre(0.5 * (board.innerCols - 1) * board.squareSize,
                          0.5 * (board.innerRows - 1) * board.squareSize, 0.0);
  BoardPose pose;
  pose.rotation = r;
  pose.translation = distance * c - r * centre;
  return pose;
}

GrayImage renderCheckerboard(const FisheyeLens& lens, const CheckerboardSpec& board,
                             const BoardPose& pose, const CheckerboardRenderOptions& options) {
  FisheyeLens cam = lens;
  cam.cameraToWorld = glm::dmat3(1.0);
  GrayImage img;
  img.width = lens.width;
  img.height = lens.height;
  img.pixels.assign(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height),
                    options.background);
  const int ss = std::max(1, options.supersample);
  const glm::dvec3 normal = pose.rotation[2];  // board z in the camera frame
  const double planeOffset = glm::dot(normal, pose.translation);
  const glm::dmat3 toBoard = glm::transpose(pose.rotation);
  const double shades[3] = {static_cast<double>(options.background),
                            static_cast<double>(options.dark),
                            static_cast<double>(options.light)};
  // Shade index (0 background, 1 dark, 2 light) of the ray through pixel position p:
  // lambda d meets the plane n.X = n.t at lambda = n.t / n.d.
  auto shadeAt = [&](const glm::dvec2& p) -> int {
    const auto d = cam.unproject(p);
    if (!d) return 0;
    const double denom = glm::dot(normal, *d);
    if (std::abs(denom) <= 1e-12) return 0;
    const double lambda = planeOffset / denom;
    if (!(lambda > 0.0)) return 0;
    const glm::dvec3 q = toBoard * (lambda * *d - pose.translation);
    return boardShade(board, q.x, q.y) + 1;
  };
  // Adaptive supersampling: a pixel whose four corners and centre agree is uniform (the squares
  // are far larger than a pixel); the others get s x s samples.
  const auto w = static_cast<std::size_t>(img.width);
  std::vector<int> top(w + 1), bottom(w + 1);
  for (int px = 0; px <= img.width; ++px) top[static_cast<std::size_t>(px)] = shadeAt({px, 0.0});
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> noise(0.0, std::max(0.0, options.noiseSigma));
  for (int py = 0; py < img.height; ++py) {
    for (int px = 0; px <= img.width; ++px) {
      bottom[static_cast<std::size_t>(px)] = shadeAt({px, py + 1.0});
    }
    for (int px = 0; px < img.width; ++px) {
      const auto x = static_cast<std::size_t>(px);
      const int centre = shadeAt({px + 0.5, py + 0.5});
      double v = shades[centre];
      if (top[x] != centre || top[x + 1] != centre || bottom[x] != centre ||
          bottom[x + 1] != centre) {
        double sum = 0.0;
        for (int sy = 0; sy < ss; ++sy) {
          for (int sx = 0; sx < ss; ++sx) {
            sum += shades[shadeAt({px + (sx + 0.5) / ss, py + (sy + 0.5) / ss})];
          }
        }
        v = sum / (ss * ss);
      }
      if (options.noiseSigma > 0.0) v += noise(rng);
      img.pixels[static_cast<std::size_t>(py) * w + x] =
          static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
    std::swap(top, bottom);
  }
  return img;
}

std::optional<std::vector<glm::dvec2>> checkerboardCorners(const FisheyeLens& lens,
                                                           const CheckerboardSpec& board,
                                                           const BoardPose& pose) {
  FisheyeLens cam = lens;
  cam.cameraToWorld = glm::dmat3(1.0);
  std::vector<glm::dvec2> corners;
  corners.reserve(static_cast<std::size_t>(board.innerCols) *
                  static_cast<std::size_t>(board.innerRows));
  for (int j = 0; j < board.innerRows; ++j) {
    for (int i = 0; i < board.innerCols; ++i) {
      const glm::dvec3 x(i * board.squareSize, j * board.squareSize, 0.0);
      const auto p = cam.project(pose.rotation * x + pose.translation);
      if (!p) return std::nullopt;
      corners.push_back(*p);
    }
  }
  return corners;
}

}  // namespace ls::capture
