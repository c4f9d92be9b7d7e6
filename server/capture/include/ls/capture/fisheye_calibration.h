#pragma once
// Geometric calibration of a fisheye camera: Kannala-Brandt (cv::fisheye) from checkerboard
// views, or the ideal equidistant lens from its image circle (FisheyeLens::equidistant) with a
// tilt correction from a measured zenith pixel (tiltFromZenithPixel in lens.h).
//
// The checkerboard way: every image is searched for the board's inner corners
// (cv::findChessboardCorners, refined by cv::cornerSubPix); images without a board are skipped
// and counted; cv::fisheye::calibrate then fits fx, fy, cx, cy, k1..k4 and one pose per view,
// starting from an equidistant guess (f = shorter image side / 2 / (guessFov / 2)), which it
// needs to converge. The result's cameraToWorld is the identity: level the camera with
// tiltFromZenithPixel afterwards.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <glm/vec2.hpp>

#include "ls/capture/checkerboard.h"
#include "ls/capture/lens.h"
#include "ls/core/result.h"

namespace ls::capture {

struct FisheyeCalibrationOptions {
  CheckerboardSpec board{9, 6, 0.025};  ///< inner corners and square size (metres)
  /// Full field of view (degrees) across the image circle that just fits the shorter image
  /// side; sets the initial focal length, and half of it is the lens's maxTheta.
  double guessFovDeg = 185.0;
  /// Image-circle half-angle of the result, degrees; 0: guessFovDeg / 2. Shrunk to stay inside
  /// the range where the fitted theta_d(theta) still increases.
  double maxThetaDeg = 0.0;
  int maxIterations = 200;   ///< cv::fisheye::calibrate iterations
  int minViews = 3;          ///< fewer views with a board: an error
};

/// One image's outcome.
struct CalibrationView {
  std::string name;
  bool boardFound = false;
  double rmsPx = 0.0;  ///< this view's RMS reprojection error (views with a board)
  std::string note;    ///< why it was skipped ("no board found", "cannot read", ...)
};

struct FisheyeCalibration {
  FisheyeLens lens;
  double rmsPx = 0.0;  ///< RMS reprojection error over every corner of every used view, pixels
  std::vector<CalibrationView> views;  ///< one per input, in input order
  std::size_t viewsUsed = 0;
  /// Largest angle from the optical axis (degrees) of any corner used: the fit is
  /// extrapolated beyond it.
  double maxObservedThetaDeg = 0.0;
  std::vector<std::string> notes;  ///< e.g. maxTheta shrunk because the fit folds over
};

/// Called after each image: (images done, images in all, images with a board so far).
using CalibrationProgress = std::function<void(std::size_t, std::size_t, std::size_t)>;

/// Inner corners of the board in an 8-bit image (lens.h pixel convention, row by row as
/// OpenCV orders them), refined to sub-pixel; nullopt if no complete board is found.
std::optional<std::vector<glm::dvec2>> findCheckerboard(const GrayImage& image,
                                                         const CheckerboardSpec& board);

/// Calibrates from images in memory (all of one size); names are "view <i>".
Result<FisheyeCalibration> calibrateFisheye(std::span<const GrayImage> images,
                                            const FisheyeCalibrationOptions& options = {},
                                            const CalibrationProgress& progress = {});
/// Calibrates from image files (any format OpenCV reads, converted to 8-bit grey); unreadable
/// files and files of another size are skipped and counted like views without a board.
Result<FisheyeCalibration> calibrateFisheye(std::span<const std::filesystem::path> files,
                                            const FisheyeCalibrationOptions& options = {},
                                            const CalibrationProgress& progress = {});

}  // namespace ls::capture
