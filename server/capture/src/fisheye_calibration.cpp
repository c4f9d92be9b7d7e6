#include "ls/capture/fisheye_calibration.h"
#include "ls/core/mapping.h"  // kPi

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include "ls/io/text_util.h"

namespace ls::capture {
namespace {


using text::firstLine;

// Corners in OpenCV's pixel convention, refined; empty if no board.
std::vector<cv::Point2f> detect(const cv::Mat& gray, const CheckerboardSpec& board) {
  std::vector<cv::Point2f> corners;
  const cv::Size pattern(board.innerCols, board.innerRows);
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE |
                    cv::CALIB_CB_FAST_CHECK;
  if (!cv::findChessboardCorners(gray, pattern, corners, flags)) return {};
  if (corners.size() != static_cast<std::size_t>(board.innerCols * board.innerRows)) return {};
  // Sub-pixel window: a quarter of the smallest spacing between neighbouring corners, so the
  // window never reaches the next corner even where the fisheye squeezes the squares.
  double spacing = 1e9;
  for (int j = 0; j < board.innerRows; ++j) {
    for (int i = 0; i < board.innerCols; ++i) {
      const cv::Point2f& c = corners[static_cast<std::size_t>(j * board.innerCols + i)];
      if (i + 1 < board.innerCols) {
        spacing = std::min(spacing, static_cast<double>(cv::norm(
                                        c - corners[static_cast<std::size_t>(j * board.innerCols + i + 1)])));
      }
      if (j + 1 < board.innerRows) {
        spacing = std::min(spacing, static_cast<double>(cv::norm(
                                        c - corners[static_cast<std::size_t>((j + 1) * board.innerCols + i)])));
      }
    }
  }
  const int half = std::clamp(static_cast<int>(0.25 * spacing), 2, 11);
  cv::cornerSubPix(gray, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-4));
  return corners;
}

cv::Mat wrap(const GrayImage& image) {
  // findChessboardCorners and cornerSubPix only read their input.
  return cv::Mat(image.height, image.width, CV_8UC1,
                 const_cast<std::uint8_t*>(image.pixels.data()));  // NOLINT
}

struct Fit {
  cv::Matx33d k;
  cv::Vec4d d;
  std::vector<double> viewRms;
  double rms = 0.0;
};

Result<Fit> fit(const std::vector<std::vector<cv::Point3d>>& object,
                const std::vector<std::vector<cv::Point2d>>& image, cv::Size size,
                const FisheyeCalibrationOptions& options) {
  // Initial guess: equidistant, f = (shorter side / 2) / (fov / 2), centre of the sensor.
  const double halfFov = 0.5 * options.guessFovDeg * kPi / 180.0;
  const double f0 = 0.5 * std::min(size.width, size.height) / halfFov;
  Fit out;
  out.k = cv::Matx33d(f0, 0.0, 0.5 * size.width - kOpenCvPixelOffset, 0.0, f0,
                      0.5 * size.height - kOpenCvPixelOffset, 0.0, 0.0, 1.0);
  out.d = cv::Vec4d(0.0, 0.0, 0.0, 0.0);
  std::vector<cv::Mat> rvecs, tvecs;
  const int flags = cv::fisheye::CALIB_USE_INTRINSIC_GUESS |
                    cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
  try {
    cv::fisheye::calibrate(object, image, size, out.k, out.d, rvecs, tvecs, flags,
                           cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                            options.maxIterations, 1e-12));
  } catch (const cv::Exception& e) {
    return Error{"cv::fisheye::calibrate failed: " + firstLine(e.err)};
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(out.k(r, c))) return Error{"calibration diverged (K is not finite)"};
    }
  }
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(out.d[i])) return Error{"calibration diverged (D is not finite)"};
  }
  // Reprojection: per view RMS and the RMS over every corner.
  double sumSq = 0.0;
  std::size_t n = 0;
  for (std::size_t v = 0; v < object.size(); ++v) {
    std::vector<cv::Point2d> projected;
    cv::fisheye::projectPoints(object[v], projected, rvecs[v], tvecs[v], out.k, out.d);
    double viewSq = 0.0;
    for (std::size_t i = 0; i < projected.size(); ++i) {
      const cv::Point2d e = projected[i] - image[v][i];
      viewSq += e.dot(e);
    }
    sumSq += viewSq;
    n += projected.size();
    out.viewRms.push_back(std::sqrt(viewSq / static_cast<double>(projected.size())));
  }
  out.rms = std::sqrt(sumSq / static_cast<double>(std::max<std::size_t>(n, 1)));
  if (!std::isfinite(out.rms)) return Error{"calibration diverged (reprojection is not finite)"};
  return out;
}

// "; first skipped: NAME (NOTE)" for an error message, or "".
std::string firstProblem(const std::vector<CalibrationView>& views) {
  for (const CalibrationView& v : views) {
    if (!v.boardFound && !v.note.empty()) return "; first skipped: " + v.name + " (" + v.note + ")";
  }
  return "";
}

using Loader = std::function<Result<GrayImage>(std::size_t)>;

Result<FisheyeCalibration> calibrate(std::size_t count, const Loader& load,
                                     const std::function<std::string(std::size_t)>& nameOf,
                                     const FisheyeCalibrationOptions& options,
                                     const CalibrationProgress& progress) {
  const CheckerboardSpec& board = options.board;
  if (board.innerCols < 2 || board.innerRows < 2 || board.innerCols == board.innerRows ||
      !(board.squareSize > 0.0) || !std::isfinite(board.squareSize)) {
    return Error{"checkerboard must have at least 2x2 inner corners, a different count along "
                 "each side (so its orientation is unique) and a positive square size"};
  }
  if (!(options.guessFovDeg > 10.0 && options.guessFovDeg <= 360.0)) {
    return Error{"guess field of view must be in (10, 360] degrees"};
  }
  if (count == 0) return Error{"no calibration images given"};
  FisheyeCalibration out;
  out.views.resize(count);
  std::vector<std::vector<cv::Point3d>> object;
  std::vector<std::vector<cv::Point2d>> image;
  std::vector<std::size_t> viewOf;  // fit view -> input index
  std::vector<cv::Point3d> boardPoints;
  for (int j = 0; j < board.innerRows; ++j) {
    for (int i = 0; i < board.innerCols; ++i) {
      boardPoints.emplace_back(i * board.squareSize, j * board.squareSize, 0.0);
    }
  }
  cv::Size size(0, 0);
  std::size_t found = 0;
  for (std::size_t v = 0; v < count; ++v) {
    CalibrationView& view = out.views[v];
    view.name = nameOf(v);
    Result<GrayImage> img = load(v);
    if (!img) {
      view.note = img.error();
    } else if (size.width != 0 && (img->width != size.width || img->height != size.height)) {
      view.note = "size " + std::to_string(img->width) + "x" + std::to_string(img->height) +
                  " differs from the first image's " + std::to_string(size.width) + "x" +
                  std::to_string(size.height);
    } else {
      if (size.width == 0) size = cv::Size(img->width, img->height);
      const std::vector<cv::Point2f> corners = detect(wrap(img.value()), board);
      if (corners.empty()) {
        view.note = "no board found";
      } else {
        view.boardFound = true;
        ++found;
        std::vector<cv::Point2d> pts(corners.begin(), corners.end());
        image.push_back(std::move(pts));
        object.push_back(boardPoints);
        viewOf.push_back(v);
      }
    }
    if (progress) progress(v + 1, count, found);
  }
  const std::size_t minViews = static_cast<std::size_t>(std::max(1, options.minViews));
  if (found < minViews) {
    return Error{"a " + std::to_string(board.innerCols) + "x" + std::to_string(board.innerRows) +
                 " board was found in " + std::to_string(found) + " of " +
                 std::to_string(count) + " images; at least " + std::to_string(minViews) +
                 " are needed" + firstProblem(out.views)};
  }
  Result<Fit> first = fit(object, image, size, options);
  if (!first) return Error{first.error()};
  Fit best = first.value();
  // Drop views far worse than the rest (a misdetected board) and fit once more.
  std::vector<double> sorted = best.viewRms;
  std::sort(sorted.begin(), sorted.end());
  const double medianRms = sorted[sorted.size() / 2];
  const double limit = std::max(1.0, 4.0 * medianRms);
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < best.viewRms.size(); ++i) {
    if (best.viewRms[i] <= limit) keep.push_back(i);
  }
  if (keep.size() < best.viewRms.size() && keep.size() >= minViews) {
    std::vector<std::vector<cv::Point3d>> o2;
    std::vector<std::vector<cv::Point2d>> i2;
    std::vector<std::size_t> v2;
    for (std::size_t i = 0; i < best.viewRms.size(); ++i) {
      if (best.viewRms[i] <= limit) {
        o2.push_back(object[i]);
        i2.push_back(image[i]);
        v2.push_back(viewOf[i]);
      } else {
        out.views[viewOf[i]].boardFound = true;
        out.views[viewOf[i]].rmsPx = best.viewRms[i];
        out.views[viewOf[i]].note = "dropped: reprojection error " +
                                    std::to_string(best.viewRms[i]) + " px";
      }
    }
    Result<Fit> second = fit(o2, i2, size, options);
    if (!second) return Error{second.error()};
    out.notes.push_back("dropped " + std::to_string(best.viewRms.size() - keep.size()) +
                        " view(s) with a reprojection error above " + std::to_string(limit) +
                        " px");
    best = second.value();
    object = std::move(o2);
    image = std::move(i2);
    viewOf = std::move(v2);
  }
  for (std::size_t i = 0; i < viewOf.size(); ++i) out.views[viewOf[i]].rmsPx = best.viewRms[i];
  out.viewsUsed = viewOf.size();
  out.rmsPx = best.rms;

  FisheyeLens& lens = out.lens;
  lens.width = size.width;
  lens.height = size.height;
  lens.fx = best.k(0, 0);
  lens.fy = best.k(1, 1);
  lens.cx = best.k(0, 2) + kOpenCvPixelOffset;
  lens.cy = best.k(1, 2) + kOpenCvPixelOffset;
  lens.k = {best.d[0], best.d[1], best.d[2], best.d[3]};
  const double maxThetaDeg =
      options.maxThetaDeg > 0.0 ? options.maxThetaDeg : 0.5 * options.guessFovDeg;
  lens.maxThetaRad = std::min(maxThetaDeg, 180.0) * kPi / 180.0;
  lens.cameraToWorld = glm::dmat3(1.0);
  // Keep maxTheta inside the range where theta_d(theta) increases (1 + 3 k1 t^2 + ... > 0).
  constexpr int kSteps = 4096;
  for (int i = 1; i <= kSteps; ++i) {
    const double t = lens.maxThetaRad * i / kSteps;
    const double t2 = t * t;
    const double slope =
        1.0 + t2 * (3.0 * lens.k[0] + t2 * (5.0 * lens.k[1] + t2 * (7.0 * lens.k[2] + t2 * 9.0 * lens.k[3])));
    if (!(slope > 0.0)) {
      const double shrunk = 0.98 * lens.maxThetaRad * (i - 1) / kSteps;
      out.notes.push_back("the fitted distortion folds over at " + std::to_string(t * 180.0 / kPi) +
                          " deg; image circle limited to " + std::to_string(shrunk * 180.0 / kPi) +
                          " deg");
      lens.maxThetaRad = shrunk;
      break;
    }
  }
  if (Status s = validateLens(lens); !s) return Error{"calibrated lens is unusable: " + s.error()};
  // The widest angle any used corner was seen at.
  FisheyeLens probe = lens;
  probe.maxThetaRad = kPi;
  double maxTheta = 0.0;
  for (const auto& view : image) {
    for (const cv::Point2d& p : view) {
      const double a = (p.x + kOpenCvPixelOffset - lens.cx) / lens.fx;
      const double b = (p.y + kOpenCvPixelOffset - lens.cy) / lens.fy;
      if (const auto t = probe.undistortTheta(std::hypot(a, b))) maxTheta = std::max(maxTheta, *t);
    }
  }
  out.maxObservedThetaDeg = maxTheta * 180.0 / kPi;
  return out;
}

}  // namespace

std::optional<std::vector<glm::dvec2>> findCheckerboard(const GrayImage& image,
                                                         const CheckerboardSpec& board) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    return std::nullopt;
  }
  const std::vector<cv::Point2f> corners = detect(wrap(image), board);
  if (corners.empty()) return std::nullopt;
  std::vector<glm::dvec2> out;
  out.reserve(corners.size());
  for (const cv::Point2f& c : corners) {
    out.emplace_back(static_cast<double>(c.x) + kOpenCvPixelOffset, static_cast<double>(c.y) + kOpenCvPixelOffset);
  }
  return out;
}

Result<FisheyeCalibration> calibrateFisheye(std::span<const GrayImage> images,
                                            const FisheyeCalibrationOptions& options,
                                            const CalibrationProgress& progress) {
  return calibrate(
      images.size(),
      [&](std::size_t i) -> Result<GrayImage> {
        const GrayImage& img = images[i];
        if (img.width <= 0 || img.height <= 0 ||
            img.pixels.size() != static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height)) {
          return Error{"empty or inconsistent image"};
        }
        return img;
      },
      [](std::size_t i) { return "view " + std::to_string(i); }, options, progress);
}

Result<FisheyeCalibration> calibrateFisheye(std::span<const std::filesystem::path> files,
                                            const FisheyeCalibrationOptions& options,
                                            const CalibrationProgress& progress) {
  return calibrate(
      files.size(),
      [&](std::size_t i) -> Result<GrayImage> {
        cv::Mat m;
        try {
          m = cv::imread(files[i].string(), cv::IMREAD_GRAYSCALE);
        } catch (const cv::Exception& e) {
          return Error{"cannot read (" + firstLine(e.err) + ")"};
        }
        if (m.empty()) return Error{"cannot read as an image"};
        if (m.depth() != CV_8U) m.convertTo(m, CV_8U, 1.0 / 256.0);
        GrayImage img;
        img.width = m.cols;
        img.height = m.rows;
        img.pixels.resize(static_cast<std::size_t>(m.cols) * static_cast<std::size_t>(m.rows));
        for (int y = 0; y < m.rows; ++y) {
          std::copy_n(m.ptr<std::uint8_t>(y), m.cols,
                      img.pixels.begin() + static_cast<std::ptrdiff_t>(y) * m.cols);
        }
        return img;
      },
      [&](std::size_t i) { return files[i].string(); }, options, progress);
}

}  // namespace ls::capture
