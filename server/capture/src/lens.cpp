#include "ls/capture/lens.h"
#include "ls/core/mapping.h"  // kPi

#include <algorithm>
#include <cmath>
#include <exception>
#include <numbers>
#include <string>
#include <system_error>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include "ls/io/text_util.h"

namespace ls::capture {
namespace {

constexpr int kMaxSensorSide = 65536;


bool finite(double v) { return std::isfinite(v); }

// d theta_d / d theta = 1 + 3 k1 t^2 + 5 k2 t^4 + 7 k3 t^6 + 9 k4 t^8.
double distortSlope(const std::array<double, 4>& k, double theta) {
  const double t2 = theta * theta;
  return 1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])));
}

double distort(const std::array<double, 4>& k, double theta) {
  const double t2 = theta * theta;
  return theta * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
}

using text::firstLine;

}  // namespace

FisheyeLens FisheyeLens::equidistant(int width, int height, double cx, double cy,
                                     double radiusPx, double fovDeg) {
  // r = f theta with r = radius at theta = fov / 2.
  FisheyeLens lens;
  lens.width = width;
  lens.height = height;
  lens.cx = cx;
  lens.cy = cy;
  lens.maxThetaRad = 0.5 * fovDeg * kPi / 180.0;
  lens.fx = lens.fy = radiusPx / lens.maxThetaRad;
  lens.k = {0.0, 0.0, 0.0, 0.0};
  lens.cameraToWorld = glm::dmat3(1.0);
  return lens;
}

double FisheyeLens::distortTheta(double theta) const { return distort(k, theta); }

bool FisheyeLens::isEquidistant() const {
  return std::all_of(k.begin(), k.end(), [](double c) { return c == 0.0; });
}

std::optional<double> FisheyeLens::undistortTheta(double thetaD) const {
  if (!finite(thetaD) || thetaD < 0.0) return std::nullopt;
  if (thetaD == 0.0) return 0.0;
  if (isEquidistant()) {
    if (thetaD > maxThetaRad * (1.0 + 1e-12)) return std::nullopt;
    return std::min(thetaD, maxThetaRad);
  }
  // Bracket [lo, hi] with theta_d(lo) <= thetaD <= theta_d(hi); Newton inside, bisection when a
  // step leaves the bracket or the slope is not positive, so any monotone lens converges.
  double lo = 0.0;
  double hi = maxThetaRad;
  const double fHi = distort(k, hi) - thetaD;
  if (!finite(fHi)) return std::nullopt;
  if (fHi < 0.0) {
    // Allow a rounding-level overshoot at the rim of the circle.
    if (fHi < -1e-12 * thetaD) return std::nullopt;
    return hi;
  }
  double theta = std::clamp(thetaD, lo, hi);
  for (int it = 0; it < 100; ++it) {
    const double f = distort(k, theta) - thetaD;
    if (f == 0.0) return theta;
    if (f < 0.0) lo = theta;
    else hi = theta;
    const double slope = distortSlope(k, theta);
    if (slope > 0.0) {
      const double step = f / slope;
      if (std::abs(step) <= 1e-15 * std::max(1.0, theta)) return std::clamp(theta - step, lo, hi);
      const double next = theta - step;
      if (next > lo && next < hi) {
        theta = next;
        continue;
      }
    }
    if (hi - lo <= 1e-15 * std::max(1.0, hi)) return 0.5 * (lo + hi);
    theta = 0.5 * (lo + hi);
  }
  return theta;
}

std::optional<glm::dvec2> FisheyeLens::project(const glm::dvec3& world) const {
  // Camera direction d = R^T w; theta = atan2(|d_xy|, d_z); r = f theta_d along d_xy.
  const glm::dvec3 d = glm::transpose(cameraToWorld) * world;
  const double rho = std::hypot(d.x, d.y);
  if (!finite(rho) || !finite(d.z) || (rho == 0.0 && d.z == 0.0)) return std::nullopt;
  const double theta = std::atan2(rho, d.z);
  // The same rounding-level tolerance at the rim as undistortTheta, so unproject's rim pixels
  // project back.
  if (theta > maxThetaRad * (1.0 + 1e-12)) return std::nullopt;
  if (rho == 0.0) return glm::dvec2(cx, cy);
  const double thetaD = distort(k, theta);
  return glm::dvec2(cx + fx * thetaD * d.x / rho, cy + fy * thetaD * d.y / rho);
}

std::optional<glm::dvec3> FisheyeLens::unproject(const glm::dvec2& pixel) const {
  // Normalised distorted coordinates (a, b) = ((u - cx) / fx, (v - cy) / fy); theta_d = |(a, b)|.
  const double a = (pixel.x - cx) / fx;
  const double b = (pixel.y - cy) / fy;
  const double thetaD = std::hypot(a, b);
  const std::optional<double> theta = undistortTheta(thetaD);
  if (!theta) return std::nullopt;
  glm::dvec3 d(0.0, 0.0, 1.0);
  if (thetaD > 0.0) {
    const double s = std::sin(*theta) / thetaD;
    d = glm::dvec3(a * s, b * s, std::cos(*theta));
  }
  return glm::normalize(cameraToWorld * d);
}

Status validateLens(const FisheyeLens& lens) {
  if (lens.width < 1 || lens.width > kMaxSensorSide || lens.height < 1 ||
      lens.height > kMaxSensorSide) {
    return Error{"sensor size " + std::to_string(lens.width) + "x" + std::to_string(lens.height) +
                 " is out of [1, 65536]"};
  }
  if (!finite(lens.fx) || !finite(lens.fy) || lens.fx <= 0.0 || lens.fy <= 0.0) {
    return Error{"focal lengths must be finite and positive (fx " + std::to_string(lens.fx) +
                 ", fy " + std::to_string(lens.fy) + ")"};
  }
  if (!finite(lens.cx) || !finite(lens.cy)) return Error{"principal point is not finite"};
  for (double c : lens.k) {
    if (!finite(c)) return Error{"distortion coefficients must be finite"};
  }
  if (!finite(lens.maxThetaRad) || lens.maxThetaRad <= 0.0 || lens.maxThetaRad > kPi + 1e-12) {
    return Error{"max_theta_deg must be in (0, 180] (got " +
                 std::to_string(lens.maxThetaRad * 180.0 / kPi) + ")"};
  }
  // theta_d(theta) strictly increasing up to the rim: its slope is a quartic in theta^2, so
  // dense sampling finds any sign change.
  constexpr int kSamples = 4096;
  for (int i = 0; i <= kSamples; ++i) {
    const double theta = lens.maxThetaRad * static_cast<double>(i) / kSamples;
    const double slope = distortSlope(lens.k, theta);
    if (!(slope > 0.0) || !finite(distort(lens.k, theta))) {
      return Error{"distortion folds over: theta_d(theta) stops increasing at theta = " +
                   std::to_string(theta * 180.0 / kPi) + " deg, inside the image circle"};
    }
  }
  const glm::dmat3& r = lens.cameraToWorld;
  for (int c = 0; c < 3; ++c) {
    for (int row = 0; row < 3; ++row) {
      if (!finite(r[c][row])) return Error{"camera_to_world is not finite"};
    }
  }
  const glm::dmat3 rtr = glm::transpose(r) * r;
  double dev = 0.0;
  for (int c = 0; c < 3; ++c) {
    for (int row = 0; row < 3; ++row) {
      dev = std::max(dev, std::abs(rtr[c][row] - (c == row ? 1.0 : 0.0)));
    }
  }
  if (dev > 1e-6) {
    return Error{"camera_to_world is not a rotation (|R^T R - I| = " + std::to_string(dev) + ")"};
  }
  if (glm::determinant(r) <= 0.0) {
    return Error{"camera_to_world is a reflection (determinant < 0), not a rotation"};
  }
  return {};
}

Result<glm::dmat3> tiltFromZenithPixel(const FisheyeLens& lens, const glm::dvec2& zenithPixel) {
  // c = the pixel's camera direction; R = rotation about c x z by angle acos(c . z) (Rodrigues).
  FisheyeLens level = lens;
  level.cameraToWorld = glm::dmat3(1.0);
  const std::optional<glm::dvec3> c = level.unproject(zenithPixel);
  if (!c) {
    return Error{"zenith pixel (" + std::to_string(zenithPixel.x) + ", " +
                 std::to_string(zenithPixel.y) + ") lies outside the image circle"};
  }
  const glm::dvec3 z(0.0, 0.0, 1.0);
  const glm::dvec3 axis = glm::cross(*c, z);
  const double s = glm::length(axis);
  const double cosA = glm::dot(*c, z);
  if (s < 1e-15) {
    if (cosA > 0.0) return glm::dmat3(1.0);
    return Error{"zenith pixel looks straight down the optical axis's opposite"};
  }
  const glm::dvec3 u = axis / s;
  // R = cos a I + sin a [u]x + (1 - cos a) u u^T, columns in glm order.
  glm::dmat3 ux(0.0);
  ux[1][0] = -u.z;
  ux[2][0] = u.y;
  ux[0][1] = u.z;
  ux[2][1] = -u.x;
  ux[0][2] = -u.y;
  ux[1][2] = u.x;
  glm::dmat3 uut(0.0);
  for (int col = 0; col < 3; ++col) {
    for (int row = 0; row < 3; ++row) uut[col][row] = u[row] * u[col];
  }
  return cosA * glm::dmat3(1.0) + s * ux + (1.0 - cosA) * uut;
}

namespace {

// Field readers: each returns an error naming the field.
Status readInt(const cv::FileNode& root, const char* name, int& out) {
  const cv::FileNode n = root[name];
  if (n.empty() || n.isNone()) return Error{std::string("missing field '") + name + "'"};
  if (!n.isInt()) return Error{std::string("field '") + name + "' is not an integer"};
  out = static_cast<int>(n);
  return {};
}

Status readReal(const cv::FileNode& root, const char* name, double& out) {
  const cv::FileNode n = root[name];
  if (n.empty() || n.isNone()) return Error{std::string("missing field '") + name + "'"};
  if (!n.isInt() && !n.isReal()) return Error{std::string("field '") + name + "' is not a number"};
  out = static_cast<double>(n);
  return {};
}

Status readMatrix(const cv::FileNode& root, const char* name, int rows, int cols, cv::Mat& out,
                  bool allowTransposed = false) {
  const cv::FileNode n = root[name];
  if (n.empty() || n.isNone()) return Error{std::string("missing field '") + name + "'"};
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty()) return Error{std::string("field '") + name + "' is not an opencv-matrix"};
  if (allowTransposed && m.rows == cols && m.cols == rows) m = m.t();
  if (m.rows != rows || m.cols != cols || m.channels() != 1) {
    return Error{std::string("field '") + name + "' must be a " + std::to_string(rows) + "x" +
                 std::to_string(cols) + " matrix (got " + std::to_string(m.rows) + "x" +
                 std::to_string(m.cols) + ")"};
  }
  m.convertTo(out, CV_64F);
  return {};
}

Status parseLens(const cv::FileNode& root, FisheyeLens& lens) {
  std::string model = "kannala_brandt";
  const cv::FileNode modelNode = root["model"];
  if (!modelNode.empty() && !modelNode.isNone()) {
    if (!modelNode.isString()) return Error{"field 'model' is not a string"};
    model = static_cast<std::string>(modelNode);
    if (model != "kannala_brandt" && model != "equidistant") {
      return Error{"unknown model '" + model + "' (expected kannala_brandt or equidistant)"};
    }
  }
  if (Status s = readInt(root, "width", lens.width); !s) return s;
  if (Status s = readInt(root, "height", lens.height); !s) return s;
  cv::Mat k;
  if (Status s = readMatrix(root, "K", 3, 3, k); !s) return s;
  if (k.at<double>(0, 1) != 0.0) return Error{"K has a skew term; skew is not supported"};
  if (k.at<double>(1, 0) != 0.0 || k.at<double>(2, 0) != 0.0 || k.at<double>(2, 1) != 0.0 ||
      k.at<double>(2, 2) != 1.0) {
    return Error{"K must be [fx 0 cx; 0 fy cy; 0 0 1]"};
  }
  lens.fx = k.at<double>(0, 0);
  lens.fy = k.at<double>(1, 1);
  lens.cx = k.at<double>(0, 2) + kOpenCvPixelOffset;
  lens.cy = k.at<double>(1, 2) + kOpenCvPixelOffset;
  cv::Mat d;
  if (Status s = readMatrix(root, "D", 4, 1, d, true); !s) return s;
  for (int i = 0; i < 4; ++i) lens.k[static_cast<std::size_t>(i)] = d.at<double>(i, 0);
  if (model == "equidistant" && !lens.isEquidistant()) {
    return Error{"model 'equidistant' must have D = 0"};
  }
  double maxThetaDeg = 0.0;
  if (Status s = readReal(root, "max_theta_deg", maxThetaDeg); !s) return s;
  lens.maxThetaRad = maxThetaDeg * kPi / 180.0;
  lens.cameraToWorld = glm::dmat3(1.0);
  const cv::FileNode rNode = root["camera_to_world"];
  if (!rNode.empty() && !rNode.isNone()) {
    cv::Mat r;
    if (Status s = readMatrix(root, "camera_to_world", 3, 3, r); !s) return s;
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) lens.cameraToWorld[col][row] = r.at<double>(row, col);
    }
  }
  return validateLens(lens);
}

}  // namespace

Result<FisheyeLens> readLens(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Error{name + ": no such lens file"};
  if (!std::filesystem::is_regular_file(path, ec)) return Error{name + ": not a regular file"};
  if (std::filesystem::file_size(path, ec) == 0) return Error{name + ": empty lens file"};
  FisheyeLens lens;
  try {
    cv::FileStorage fs(name, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return Error{name + ": cannot open or parse the lens file"};
    const cv::FileNode root = fs.root();
    if (!root.isMap()) return Error{name + ": not a lens file (expected a YAML map of fields)"};
    if (Status s = parseLens(root, lens); !s) return Error{name + ": " + s.error()};
  } catch (const cv::Exception& e) {
    return Error{name + ": not valid YAML (" + firstLine(e.err) + ")"};
  } catch (const std::exception& e) {
    return Error{name + ": cannot read the lens file (" + firstLine(e.what()) + ")"};
  }
  return lens;
}

Status writeLens(const std::filesystem::path& path, const FisheyeLens& lens) {
  const std::string name = path.string();
  if (Status s = validateLens(lens); !s) return Error{name + ": refusing to write: " + s.error()};
  std::error_code ec;
  const std::filesystem::path parent = path.parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
    return Error{name + ": cannot write: folder " + parent.string() + " does not exist"};
  }
  try {
    cv::FileStorage fs(name, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return Error{name + ": cannot open for writing"};
    fs.writeComment(
        "lightstream fisheye lens: Kannala-Brandt as cv::fisheye, theta_d = theta (1 + k1 t^2 + "
        "k2 t^4 + k3 t^6 + k4 t^8), r = f theta_d. K uses OpenCV pixel centres (integers). "
        "camera_to_world maps camera (x right, y down, z optical axis) to world (+z zenith).");
    fs << "model" << (lens.isEquidistant() ? "equidistant" : "kannala_brandt");
    fs << "width" << lens.width;
    fs << "height" << lens.height;
    const cv::Matx33d k(lens.fx, 0.0, lens.cx - kOpenCvPixelOffset, 0.0, lens.fy,
                        lens.cy - kOpenCvPixelOffset, 0.0, 0.0, 1.0);
    fs << "K" << cv::Mat(k);
    const cv::Matx41d d(lens.k[0], lens.k[1], lens.k[2], lens.k[3]);
    fs << "D" << cv::Mat(d);
    fs << "max_theta_deg" << lens.maxThetaRad * 180.0 / kPi;
    cv::Matx33d r;
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) r(row, col) = lens.cameraToWorld[col][row];
    }
    fs << "camera_to_world" << cv::Mat(r);
    fs.release();
  } catch (const cv::Exception& e) {
    return Error{name + ": cannot write the lens file (" + firstLine(e.err) + ")"};
  }
  return {};
}

}  // namespace ls::capture
