// lightstream-server calibrate fisheye | equidistant: geometric lens calibration -> lens.yaml.
//   fisheye IMAGES... : Kannala-Brandt from checkerboard views (cv::fisheye), progress on stderr.
//   equidistant       : the ideal r = f theta lens from its image circle and field of view.
// Both can level a tilted camera from the pixel where the true zenith appears.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "cli_common.h"
#include "ls/capture/fisheye_calibration.h"
#include "ls/capture/lens.h"
#include "ls/io/sequence.h"

namespace ls::cli {

void addCalibrateFisheyeCommands(CLI::App& calibrate);

namespace {

// "X,Y" -> (X, Y), both finite.
glm::dvec2 parsePoint(const std::string& text, const char* what) {
  const auto comma = text.find(',');
  glm::dvec2 p(0.0);
  if (comma != std::string::npos) {
    const char* b = text.data();
    const auto r1 = std::from_chars(b, b + comma, p.x);
    const auto r2 = std::from_chars(b + comma + 1, b + text.size(), p.y);
    if (r1.ec == std::errc() && r1.ptr == b + comma && r2.ec == std::errc() &&
        r2.ptr == b + text.size() && std::isfinite(p.x) && std::isfinite(p.y)) {
      return p;
    }
  }
  throw UserError(std::string(what) + " '" + text + "' is not X,Y (pixels, e.g. 512,512)");
}

// "9x6" -> inner corners (columns, rows).
capture::CheckerboardSpec parseBoard(const std::string& text, double squareMm) {
  const auto x = text.find_first_of("xX");
  capture::CheckerboardSpec b;
  const char* s = text.data();
  if (x != std::string::npos) {
    const auto r1 = std::from_chars(s, s + x, b.innerCols);
    const auto r2 = std::from_chars(s + x + 1, s + text.size(), b.innerRows);
    if (r1.ec == std::errc() && r1.ptr == s + x && r2.ec == std::errc() &&
        r2.ptr == s + text.size() && b.innerCols >= 2 && b.innerRows >= 2 &&
        b.innerCols <= 100 && b.innerRows <= 100) {
      b.squareSize = squareMm / 1000.0;
      return b;
    }
  }
  throw UserError("board '" + text + "' is not COLSxROWS inner corners (e.g. 9x6)");
}

// Replaces the lens's cameraToWorld with the levelling rotation of a measured zenith pixel.
void applyZenith(capture::FisheyeLens& lens, const std::string& zenithPixel) {
  if (zenithPixel.empty()) return;
  const glm::dvec2 z = parsePoint(zenithPixel, "--zenith-pixel");
  Result<glm::dmat3> r = capture::tiltFromZenithPixel(lens, z);
  if (!r) throw UserError("--zenith-pixel: " + r.error());
  lens.cameraToWorld = r.value();
  const double tiltDeg = std::acos(std::clamp(lens.cameraToWorld[2][2], -1.0, 1.0)) * 180.0 /
                         std::numbers::pi;
  std::printf("tilt correction: the camera leans %.3f deg from the zenith\n", tiltDeg);
}

void writeOut(const std::string& path, const capture::FisheyeLens& lens) {
  if (Status s = capture::writeLens(path, lens); !s) throw UserError(s.error());
  std::printf("wrote %s\n", path.c_str());
}

// One progress line on stderr, redrawn with \r: "[#####     ] 12/24 images, 10 with a board".
void drawProgress(std::size_t done, std::size_t total, std::size_t withBoard) {
  constexpr std::size_t kBar = 30;
  const std::size_t filled = total == 0 ? kBar : done * kBar / total;
  std::string bar(filled, '#');
  bar.resize(kBar, ' ');
  std::fprintf(stderr, "\r[%s] %zu/%zu images, %zu with a board", bar.c_str(), done, total,
               withBoard);
  if (done == total) std::fputc('\n', stderr);
  std::fflush(stderr);
}

struct FisheyeCommandOptions {
  std::vector<std::string> inputs;
  std::string output;
  std::string board = "9x6";
  double squareMm = 25.0;
  double guessFovDeg = 185.0;
  double maxThetaDeg = 0.0;
  std::string zenithPixel;
  bool quiet = false;
};

void runFisheye(const FisheyeCommandOptions& o) {
  capture::FisheyeCalibrationOptions options;
  options.board = parseBoard(o.board, o.squareMm);
  options.guessFovDeg = o.guessFovDeg;
  options.maxThetaDeg = o.maxThetaDeg;
  Result<std::vector<std::filesystem::path>> files = expandInputs(o.inputs);
  if (!files) throw UserError(files.error());
  const capture::CalibrationProgress progress =
      o.quiet ? capture::CalibrationProgress{} : capture::CalibrationProgress{drawProgress};
  Result<capture::FisheyeCalibration> r = capture::calibrateFisheye(
      std::span<const std::filesystem::path>(files.value()), options, progress);
  if (!r) throw UserError(r.error());
  capture::FisheyeCalibration& c = r.value();
  const capture::CalibrationView* worst = nullptr;
  for (const capture::CalibrationView& v : c.views) {
    if (!v.note.empty()) spdlog::warn("{}: {}", v.name, v.note);
    if (v.boardFound && v.note.empty() && (!worst || v.rmsPx > worst->rmsPx)) worst = &v;
  }
  for (const std::string& n : c.notes) spdlog::warn("{}", n);
  const capture::FisheyeLens& lens = c.lens;
  std::printf("Kannala-Brandt fit from %zu of %zu images (%dx%d board, %.4g mm squares)\n",
              c.viewsUsed, c.views.size(), options.board.innerCols, options.board.innerRows,
              o.squareMm);
  std::printf("RMS reprojection error %.4f px", c.rmsPx);
  if (worst) std::printf(" (worst view %.4f px: %s)", worst->rmsPx, worst->name.c_str());
  std::printf("\nfocal length fx %.4f fy %.4f px, principal point (%.3f, %.3f)\n", lens.fx,
              lens.fy, lens.cx, lens.cy);
  std::printf("k1..k4 %.6g %.6g %.6g %.6g; corners seen up to %.1f deg off-axis, image circle "
              "%.1f deg\n",
              lens.k[0], lens.k[1], lens.k[2], lens.k[3], c.maxObservedThetaDeg,
              lens.maxThetaRad * 180.0 / std::numbers::pi);
  applyZenith(c.lens, o.zenithPixel);
  writeOut(o.output, c.lens);
}

struct EquidistantCommandOptions {
  std::string size;
  std::string centre;
  double radiusPx = 0.0;
  double fovDeg = 180.0;
  std::string zenithPixel;
  std::string output;
};

void runEquidistant(const EquidistantCommandOptions& o) {
  const Size2 size = parseSize(o.size);
  const glm::dvec2 c = parsePoint(o.centre, "--centre");
  if (!(o.radiusPx > 0.0) || !std::isfinite(o.radiusPx)) {
    throw UserError("--radius must be a positive number of pixels");
  }
  if (!(o.fovDeg > 0.0 && o.fovDeg <= 360.0)) throw UserError("--fov must be in (0, 360] degrees");
  capture::FisheyeLens lens =
      capture::FisheyeLens::equidistant(size.width, size.height, c.x, c.y, o.radiusPx, o.fovDeg);
  if (Status s = capture::validateLens(lens); !s) throw UserError(s.error());
  std::printf("equidistant lens %dx%d: f %.4f px (radius %.4g px at %.4g deg off-axis), centre "
              "(%.3f, %.3f)\n",
              size.width, size.height, lens.fx, o.radiusPx, 0.5 * o.fovDeg, c.x, c.y);
  applyZenith(lens, o.zenithPixel);
  writeOut(o.output, lens);
}

}  // namespace

void addCalibrateFisheyeCommands(CLI::App& calibrate) {
  auto f = std::make_shared<FisheyeCommandOptions>();
  CLI::App* fisheye = calibrate.add_subcommand(
      "fisheye",
      "Kannala-Brandt lens (cv::fisheye) from checkerboard images; prints the RMS reprojection "
      "error and the focal length and writes the lens YAML");
  fisheye->add_option("images", f->inputs,
                      "Checkerboard images: files, folders (sorted by name) or globs")
      ->required();
  fisheye->add_option("-o,--out", f->output, "Lens file to write (YAML)")->required();
  fisheye->add_option("--board", f->board, "Inner corners COLSxROWS (not square)")
      ->capture_default_str();
  fisheye->add_option("--square-mm", f->squareMm, "Edge of one square, millimetres")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  fisheye->add_option("--guess-fov", f->guessFovDeg,
                      "Rough full field of view (degrees) of the image circle that fits the "
                      "shorter image side: the starting focal length")
      ->capture_default_str()
      ->check(CLI::Range(10.0, 360.0));
  fisheye->add_option("--max-theta", f->maxThetaDeg,
                      "Image-circle half-angle of the lens, degrees (default: guess-fov / 2)")
      ->check(CLI::Range(0.0, 180.0));
  fisheye->add_option("--zenith-pixel", f->zenithPixel,
                      "X,Y: the pixel where the true zenith appears; levels a tilted camera");
  fisheye->add_flag("-q,--quiet", f->quiet, "No progress bar");
  fisheye->callback([f] { runFisheye(*f); });

  auto e = std::make_shared<EquidistantCommandOptions>();
  CLI::App* eq = calibrate.add_subcommand(
      "equidistant",
      "Ideal equidistant lens (r = f theta) from its image circle and field of view. Pixel "
      "coordinates put pixel centres at integer + 0.5: the centre of a 1024-wide image is 512");
  eq->add_option("--size", e->size, "Sensor size WxH, pixels")->required();
  eq->add_option("--centre,--center", e->centre, "X,Y: centre of the image circle, pixels")
      ->required();
  eq->add_option("--radius", e->radiusPx, "Radius of the image circle, pixels")->required();
  eq->add_option("--fov", e->fovDeg, "Full field of view across the circle, degrees")
      ->required();
  eq->add_option("--zenith-pixel", e->zenithPixel,
                 "X,Y: the pixel where the true zenith appears; levels a tilted camera");
  eq->add_option("-o,--out", e->output, "Lens file to write (YAML)")->required();
  eq->callback([e] { runEquidistant(*e); });
}

}  // namespace ls::cli
