// lightstream-server calibrate photometric: gray patches -> logarithmic response YAML (the
// paper's HDR camera, Sec. 5.1); calibrate merge: an exposure series -> Debevec-Malik table.
#include "cmd_calibrate_photometric.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.h"
#include "ls/capture/photometric_calibration.h"
#include "ls/capture/response.h"
#include "ls/io/image_io.h"

namespace ls::cli {
namespace {

using capture::PatchResidual;

struct PhotometricOptions {
  std::string patches;
  std::string output;
  int bits = 12;
};

struct MergeOptions {
  std::vector<std::string> images;
  std::vector<double> exposures;
  std::string output;
  std::string hdr;  // empty: no merged image
  int bits = 0;     // 0: the files' depth
  double lambda = capture::DebevecOptions{}.lambda;
  int samples = 0;
  int knots = 0;
};

void printRow(const char* role, const PatchResidual& r) {
  std::printf("  %-6s %5d  %12.6g  %9.2f  %9.2f  %+8.2f  %+8.3f%%\n", role, r.patch.line, r.patch.luminance,
              r.patch.code, r.predictedCode, r.codeResidual, 100.0 * r.relativeError);
}

void runPhotometric(const PhotometricOptions& o) {
  Result<capture::PatchSet> set = capture::readPatches(o.patches, o.bits);
  if (!set) throw UserError(set.error());
  Result<capture::LogFit> fit = capture::fitLogResponse(set->fit, o.bits);
  if (!fit) throw UserError(o.patches + ": " + fit.error());
  const capture::Response response = fit->response();
  Result<std::vector<PatchResidual>> checked = capture::checkResponse(response, set->check);
  if (!checked) throw UserError(o.patches + ": " + checked.error());
  const std::vector<PatchResidual>& check = checked.value();

  std::printf("logarithmic fit over %zu patches (%d bits): code = a ln(L) + b\n", set->fit.size(), o.bits);
  std::printf("  a = %.6f codes per e-fold (%.2f codes per decade), b = %.6f\n", fit->a, fit->a * std::log(10.0),
              fit->b);
  std::printf("  %-6s %5s  %12s  %9s  %9s  %8s  %9s\n", "role", "line", "luminance", "code", "fit code",
              "residual", "lum error");
  for (const PatchResidual& r : fit->residuals) printRow("fit", r);
  double checkMax = 0.0;
  for (const PatchResidual& r : check) {
    printRow("check", r);
    checkMax = std::max(checkMax, std::abs(r.relativeError));
  }
  std::printf("fit: rms residual %.3f codes, max |lum error| %.3f%%", fit->rmsCodeResidual,
              100.0 * fit->maxRelativeError);
  if (check.empty()) {
    std::printf("; no check patches\n");
  } else {
    std::printf("; check (%zu patches): max |lum error| %.3f%%\n", check.size(), 100.0 * checkMax);
  }
  const double lo = capture::radianceAtCode(response, 0.0);
  const double hi = capture::radianceAtCode(response, std::ldexp(1.0, o.bits) - 1.0);
  std::printf("codes 0..%d cover luminance %.4g .. %.4g (%.1f decades)\n", (1 << o.bits) - 1, lo, hi,
              std::log10(hi / lo));
  if (Status s = capture::writeResponse(o.output, response); !s) throw UserError(s.error());
  std::printf("wrote %s\n", o.output.c_str());
}

void runMerge(const MergeOptions& o) {
  if (o.images.size() != o.exposures.size()) {
    throw UserError(std::to_string(o.images.size()) + " images but " + std::to_string(o.exposures.size()) +
                    " exposure times (--exposures us1,us2,...)");
  }
  std::vector<capture::RawFrame> frames;
  frames.reserve(o.images.size());
  for (const std::string& path : o.images) {
    Result<capture::RawFrame> f = capture::readExposureImage(path, o.bits);
    if (!f) throw UserError(f.error());
    frames.push_back(std::move(f.value()));
  }
  capture::DebevecOptions options;
  options.lambda = o.lambda;
  options.samples = o.samples;
  options.knots = o.knots;
  Result<capture::DebevecFit> fit = capture::fitDebevecMalik(frames, o.exposures, options);
  if (!fit) throw UserError(fit.error());
  const int bits = frames.front().bitDepth;
  std::printf("Debevec-Malik fit: %zu exposures, %d-bit codes, %zu knots, %d samples, %d equations, lambda %g\n",
              frames.size(), bits, fit->g.size(), fit->samples, fit->equations, o.lambda);
  std::printf("  residual g(Z) - ln E - ln dt: rms %.4f (%.2f%%), hat-weighted rms %.4f (%.2f%%)\n", fit->rmsResidual,
              100.0 * std::expm1(fit->rmsResidual), fit->weightedRmsResidual,
              100.0 * std::expm1(fit->weightedRmsResidual));
  if (fit->monotoneFixes > 0) std::printf("  %d knots raised to keep the curve non-decreasing\n", fit->monotoneFixes);
  // The curve at a few codes, relative to the middle code.
  const int top = (1 << bits) - 1;
  const double mid = static_cast<double>(fit->response.radiance(static_cast<std::uint32_t>(top / 2)));
  std::printf("  %8s  %12s  %10s\n", "code", "E dt (us)", "g - g(mid)");
  for (int i = 0; i <= 8; ++i) {
    const auto z = static_cast<std::uint32_t>(std::lround(top * i / 8.0));
    const double L = static_cast<double>(fit->response.radiance(z));
    std::printf("  %8u  %12.5g  %+10.4f\n", z, L, L > 0.0 ? std::log(L / mid) : -INFINITY);
  }
  if (Status s = capture::writeResponse(o.output, fit->response); !s) throw UserError(s.error());
  std::printf("wrote %s\n", o.output.c_str());
  if (!o.hdr.empty()) {
    Result<Image> merged = capture::mergeExposures(frames, o.exposures, fit->response);
    if (!merged) throw UserError(merged.error());
    float lo = 0.0f, hi = 0.0f;
    for (float v : merged->rgb) {
      if (v > 0.0f && (lo == 0.0f || v < lo)) lo = v;
      hi = std::max(hi, v);
    }
    if (Status s = writeImage(o.hdr, merged.value()); !s) throw UserError(s.error());
    std::printf("wrote %s (%dx%d, radiance %.4g .. %.4g, %.1f decades)\n", o.hdr.c_str(), merged->width,
                merged->height, static_cast<double>(lo), static_cast<double>(hi),
                lo > 0.0f ? std::log10(static_cast<double>(hi) / static_cast<double>(lo)) : 0.0);
  }
}

}  // namespace

void addCalibratePhotometricCommands(CLI::App& calibrate) {
  auto p = std::make_shared<PhotometricOptions>();
  CLI::App* photometric = calibrate.add_subcommand(
      "photometric", "Fit a logarithmic sensor response code = a ln(L) + b to gray patches of known luminance");
  photometric->add_option("patches", p->patches, "Patches CSV: luminance,code,role (role fit or check)")
      ->required();
  photometric->add_option("-o,--out", p->output, "Response YAML to write")->required();
  photometric->add_option("--bits", p->bits, "Sensor code depth")->capture_default_str()->check(CLI::Range(1, 16));
  photometric->callback([p] { runPhotometric(*p); });

  auto m = std::make_shared<MergeOptions>();
  CLI::App* merge = calibrate.add_subcommand(
      "merge", "Recover a camera response curve (Debevec-Malik) from exposures of a static scene");
  merge->add_option("images", m->images, "8- or 16-bit images of one static scene, one per exposure")
      ->required()
      ->expected(2, -1);
  merge->add_option("--exposures", m->exposures, "Exposure times in microseconds, one per image")
      ->required()
      ->delimiter(',')
      ->allow_extra_args(false);  // one comma-separated token: the images follow
  merge->add_option("-o,--out", m->output, "Response YAML (a table) to write")->required();
  merge->add_option("--hdr", m->hdr, "Also write the merged radiance image (.exr, .hdr or .pfm)");
  merge->add_option("--bits", m->bits, "Code depth of the images (0: the files' 8 or 16)")
      ->capture_default_str()
      ->check(CLI::Range(0, 16));
  merge->add_option("--lambda", m->lambda, "Smoothness weight")->capture_default_str()->check(CLI::NonNegativeNumber);
  merge->add_option("--samples", m->samples, "Pixel samples (0: automatic)")->capture_default_str()->check(CLI::Range(0, 2000));
  merge->add_option("--knots", m->knots, "Curve knots (0: one per code up to 1024)")
      ->capture_default_str()
      ->check(CLI::Range(0, 2048));
  merge->callback([m] { runMerge(*m); });
}

}  // namespace ls::cli
