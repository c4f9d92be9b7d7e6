#include "ls/io/preview.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ls/core/mapping.h"
#include "ls/core/sanitize.h"

namespace ls {
namespace {

constexpr int kMinSize = 8;
constexpr int kMaxSize = 16384;
constexpr int kSubsamples = 2;  ///< per axis, per pixel

bool validMap(const PolarMap& map) {
  return map.width >= 1 && map.height >= 1 && map.rgb.size() == 3 * map.cellCount();
}

/// sRGB encoding of a linear value in [0, 1].
double srgbEncode(double c) {
  return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
}

std::uint8_t toByte(double c) {
  return static_cast<std::uint8_t>(std::lround(255.0 * std::clamp(c, 0.0, 1.0)));
}

/// The exposure scale key / Lavg, with Lavg = exp(Sum dw log(delta + Y) / 2pi) over the cells
/// and delta = 1e-6 max Y keeping black cells finite; 0 for a black map.
double exposureScale(const PolarMap& map, const PreviewOptions& options) {
  double maxY = 0.0;
  for (std::size_t k = 0; k < map.rgb.size(); k += 3) {
    const double y = luminance(map.rgb[k], map.rgb[k + 1], map.rgb[k + 2]);
    if (std::isfinite(y)) maxY = std::max(maxY, y);
  }
  if (!(maxY > 0.0)) return 0.0;
  const double delta = 1e-6 * maxY;
  double sum = 0.0;
  double omega = 0.0;
  for (int i = 0; i < map.height; ++i) {
    const double dw = polarCellSolidAngle(i, map.width, map.height);
    for (int j = 0; j < map.width; ++j) {
      const float* c = map.cell(j, i);
      const double y = sanitizeRadiance(luminance(c[0], c[1], c[2]));
      sum += dw * std::log(delta + y);
      omega += dw;
    }
  }
  const double logAverage = std::exp(sum / omega);
  return options.key / logAverage * std::exp2(options.exposureStops);
}

}  // namespace

glm::dvec2 previewFromDirection(const glm::dvec3& w, int size, bool viewFromBelow) {
  const Spherical s = directionToSpherical(w);
  const double half = 0.5 * size;
  const double r = half * s.theta / kHalfPi;
  const double sy = viewFromBelow ? std::sin(s.phi) : -std::sin(s.phi);
  return {half + r * std::cos(s.phi), half + r * sy};
}

bool directionFromPreview(const glm::dvec2& xy, int size, bool viewFromBelow, glm::dvec3& w) {
  const double half = 0.5 * size;
  const double dx = (xy.x - half) / half;
  const double dy = (xy.y - half) / half;
  const double r = std::sqrt(dx * dx + dy * dy);
  if (r > 1.0) return false;
  // r = theta / (pi/2); phi from the picture angle, y flipped unless seen from below.
  double phi = std::atan2(viewFromBelow ? dy : -dy, dx);
  if (phi < 0.0) phi += kTwoPi;
  w = sphericalToDirection(phi, r * kHalfPi);
  return true;
}

PreviewPicture renderPreview(const PolarMap& map, const LightSet& lights,
                             const PreviewOptions& options) {
  const int size = std::clamp(options.size, kMinSize, kMaxSize);
  PreviewPicture pic;
  pic.width = size;
  pic.height = size;
  pic.rgb.assign(3 * static_cast<std::size_t>(size) * size, 0);
  if (!validMap(map)) return pic;

  // Radiance: the mean of kSubsamples^2 nearest-cell lookups per pixel, then tone mapping.
  const double scale = exposureScale(map, options);
  const double step = 1.0 / kSubsamples;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      double rgb[3] = {0.0, 0.0, 0.0};
      for (int sy = 0; sy < kSubsamples; ++sy) {
        for (int sx = 0; sx < kSubsamples; ++sx) {
          const glm::dvec2 p(x + (sx + 0.5) * step, y + (sy + 0.5) * step);
          glm::dvec3 w;
          if (!directionFromPreview(p, size, options.viewFromBelow, w)) continue;
          const Cell cell = directionToPolarCell(w, map.width, map.height);
          const float* c = map.cell(cell.j, cell.i);
          const glm::dvec3 v = sanitizedRadiance(c);
          for (int k = 0; k < 3; ++k) rgb[k] += v[k];
        }
      }
      // Reinhard on luminance: L = scale Y, Ld = L / (1 + L), colour scaled by Ld / L.
      const double inv = scale / (kSubsamples * kSubsamples);
      for (double& v : rgb) v *= inv;
      const double lum = luminance(rgb[0], rgb[1], rgb[2]);
      if (!(lum > 0.0) || !std::isfinite(lum)) continue;
      const double k = 1.0 / (1.0 + lum);
      std::uint8_t* out = pic.rgb.data() + 3 * (static_cast<std::size_t>(y) * size + x);
      for (int ch = 0; ch < 3; ++ch) out[ch] = toByte(srgbEncode(std::min(1.0, rgb[ch] * k)));
    }
  }

  if (!options.drawLights || lights.empty()) return pic;
  // Lights: radius r0 (Y / Ymean)^(1/4), Ymean the mean light luminance, clamped to be seen.
  double meanY = 0.0;
  for (const glm::vec3& c : lights.rgb) meanY += luminance(c.x, c.y, c.z);
  meanY /= static_cast<double>(lights.size());
  cv::Mat canvas(size, size, CV_8UC3, pic.rgb.data());
  const double base = options.lightRadius * size / 512.0;
  const int thickness = std::max(1, size / 512);
  constexpr int kShift = 4;  // sub-pixel bits for cv::circle
  const double one = static_cast<double>(1 << kShift);
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const glm::dvec3 d(lights.direction[i]);
    const glm::dvec3 c(lights.rgb[i]);
    if (!std::isfinite(d.x + d.y + d.z) || !std::isfinite(c.x + c.y + c.z)) continue;
    if (d.z < 0.0 || (d.x == 0.0 && d.y == 0.0 && d.z == 0.0)) continue;  // below the horizon
    const double y = luminance(c.x, c.y, c.z);
    const double ratio = meanY > 0.0 ? std::max(0.0, y) / meanY : 1.0;
    const double radius = std::clamp(base * std::pow(ratio, 0.25), 1.5, size / 8.0);
    // OpenCV draws with pixel centres at integers: shift our [u, u+1) coordinates by 1/2.
    const glm::dvec2 xy = previewFromDirection(d, size, options.viewFromBelow) - 0.5;
    cv::circle(canvas,
               cv::Point(static_cast<int>(std::lround(xy.x * one)),
                         static_cast<int>(std::lround(xy.y * one))),
               static_cast<int>(std::lround(radius * one)), cv::Scalar(0, 255, 0), thickness,
               cv::LINE_AA, kShift);
  }
  return pic;
}

void drawOrientationLabels(PreviewPicture& pic, const PreviewOptions& options) {
  if (pic.width < 64 || pic.height != pic.width ||
      pic.rgb.size() != 3 * static_cast<std::size_t>(pic.width) * static_cast<std::size_t>(pic.height)) {
    return;  // too small to carry text
  }
  const int size = pic.width;
  cv::Mat canvas(size, size, CV_8UC3, pic.rgb.data());
  const double fontScale = 0.45 * size / 512.0;
  const int thin = std::max(1, static_cast<int>(std::lround(size / 512.0)));
  const int thick = thin + 2;
  const cv::Scalar yellow(255, 220, 0), dark(0, 0, 0);  // RGB order: the picture is RGB
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  const auto text = [&](const std::string& s, cv::Point at) {
    cv::putText(canvas, s, at, font, fontScale, dark, thick, cv::LINE_AA);
    cv::putText(canvas, s, at, font, fontScale, yellow, thin, cv::LINE_AA);
  };
  const auto line = [&](cv::Point a, cv::Point b) {
    cv::line(canvas, a, b, dark, thick, cv::LINE_AA);
    cv::line(canvas, a, b, yellow, thin, cv::LINE_AA);
  };
  const auto at = [&](double phi) {
    const glm::dvec2 xy = previewFromDirection(sphericalToDirection(phi, kHalfPi * 0.999), size,
                                               options.viewFromBelow);
    return cv::Point(static_cast<int>(std::lround(xy.x - 0.5)), static_cast<int>(std::lround(xy.y - 0.5)));
  };
  const int tick = std::max(6, size / 32);
  int baseline = 0;
  // phi = 0: the right end of the horizon; the tick points inwards, the text ends left of it.
  const cv::Point p0 = at(0.0);
  line(p0, {p0.x - tick, p0.y});
  const cv::Size s0 = cv::getTextSize("phi=0", font, fontScale, thick, &baseline);
  text("phi=0", {p0.x - tick - s0.width - 3, p0.y - 4});
  // phi = 90 degrees: top (from above) or bottom (from below) of the horizon.
  const cv::Point p90 = at(kHalfPi);
  const int inward = options.viewFromBelow ? -1 : 1;
  line(p90, {p90.x, p90.y + inward * tick});
  const cv::Size s90 = cv::getTextSize("phi=90", font, fontScale, thick, &baseline);
  text("phi=90", {p90.x + 5, options.viewFromBelow ? p90.y - tick / 2 : p90.y + s90.height + tick / 2});
  // Which side the hemisphere is seen from.
  text(options.viewFromBelow ? "seen from below" : "seen from above",
       {4, size - 6 - baseline});
}

Status writePreview(const std::filesystem::path& path, const PolarMap& map,
                    const LightSet& lights, const PreviewOptions& options) {
  if (!validMap(map)) return Error{path.string() + ": cannot preview an empty or ragged map"};
  if (options.size < kMinSize || options.size > kMaxSize) {
    return Error{path.string() + ": preview size " + std::to_string(options.size) +
                 " outside [8, 16384]"};
  }
  PreviewPicture pic = renderPreview(map, lights, options);
  if (options.labels) drawOrientationLabels(pic, options);
  try {
    const cv::Mat rgb(pic.height, pic.width, CV_8UC3, pic.rgb.data());
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imwrite(path.string(), bgr)) return Error{path.string() + ": cannot write preview"};
  } catch (const cv::Exception& e) {
    std::string what(e.what());
    what = what.substr(0, what.find('\n'));
    return Error{path.string() + ": cannot write preview: " + what};
  }
  return {};
}

}  // namespace ls
