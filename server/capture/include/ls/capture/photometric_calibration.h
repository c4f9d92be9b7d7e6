#pragma once
// Photometric calibration (paper Sec. 5.1). An HDR camera with a logarithmic sensor is fitted
// from gray patches of known luminance (code = a ln(L) + b, least squares in the log domain)
// and checked on held-back patches. A linear camera is calibrated from several exposures of a
// static scene (Debevec and Malik 1997: g(z) = ln E + ln dt, with a smoothness term and hat
// weights), which gives a Response::table, and such exposures merge into one radiance image.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "ls/capture/frame_source.h"
#include "ls/capture/response.h"
#include "ls/core/image.h"
#include "ls/core/result.h"

namespace ls::capture {

/// One gray patch: its mean sensor code and its known luminance (cd/m^2, or relative).
struct Patch {
  double luminance = 0.0;
  double code = 0.0;
  int line = 0;  ///< source line in the patches file (0: not from a file)
};

/// A patches file split by role.
struct PatchSet {
  std::vector<Patch> fit;    ///< role "fit": used by the least-squares fit
  std::vector<Patch> check;  ///< role "check": held back to check the fit
};

/// Parses the patches CSV: a header line "luminance,code,role", then one patch per line
/// (role fit or check); blank lines and everything after '#' are ignored. Errors name the
/// source and line: wrong field count, non-numbers, luminance <= 0 or not finite, codes
/// outside [0, 2^bits - 1] or saturated (at 0 or 2^bits - 1), unknown roles.
Result<PatchSet> parsePatches(std::string_view text, const std::string& source, int bits);
Result<PatchSet> readPatches(const std::filesystem::path& path, int bits);

/// How one patch agrees with a response.
struct PatchResidual {
  Patch patch;
  double predictedCode = 0.0;       ///< code the response gives the patch's luminance
  double codeResidual = 0.0;        ///< patch.code - predictedCode
  double predictedLuminance = 0.0;  ///< luminance the response gives the patch's code
  double relativeError = 0.0;       ///< predictedLuminance / patch.luminance - 1
};

/// The logarithmic fit code = a ln(L) + b.
struct LogFit {
  double a = 0.0;
  double b = 0.0;
  int bits = 12;
  std::vector<PatchResidual> residuals;  ///< one per fit patch, in input order
  double rmsCodeResidual = 0.0;          ///< sqrt(mean codeResidual^2), codes
  double maxRelativeError = 0.0;         ///< max |relativeError| over the fit patches
  Response response() const { return Response::logarithmic(a, b, bits); }
};

/// Least squares of code on x = ln(L): a = cov(x, code) / var(x), b = mean(code) - a mean(x).
/// Errors: fewer than 2 patches, luminance <= 0, codes outside the range or saturated, all
/// luminances equal, or a slope a <= 0 (codes that fall as luminance rises).
Result<LogFit> fitLogResponse(std::span<const Patch> fit, int bits = 12);

/// Relative luminance error of each patch under the response: L(code) / L - 1, with L(code)
/// exact for the logarithmic and linear models and interpolated between codes for tables.
std::vector<PatchResidual> checkResponse(const Response& response, std::span<const Patch> check);

/// Radiance of a fractional code: the model's formula, or the LUT interpolated linearly.
double radianceAtCode(const Response& response, double code);

// ---------------------------------------------------------------------------------------------
// Debevec-Malik multi-exposure calibration of linear (or any monotone) cameras.

struct DebevecOptions {
  /// Smoothness weight: the objective is mean_ij [w(Z_ij) r_ij]^2 + lambda mean_k [v(k)^2 g''(k)]^2
  /// with v the hat over the knots (v^2 g'' is the same at every dark code for any power law
  /// z^p, so the steep dark end of gamma and linear curves is not flattened).
  double lambda = 1000.0;
  int samples = 0;       ///< pixel samples N (0: N (P - 1) >= 8 knots, within [50, 1000])
  int knots = 0;         ///< curve knots (0: one per code up to 10 bits, else 1024)
};

struct DebevecFit {
  Response response;            ///< Model::Table: table[z] = exp(g(z)) = E dt, dt in us
  std::vector<double> g;        ///< g at the knots, g(middle knot) = 0
  int samples = 0;              ///< pixel samples used (each with its own ln E)
  int equations = 0;            ///< data equations with non-zero weight
  double rmsResidual = 0.0;     ///< sqrt(mean (g(Z) - ln E - ln dt)^2), in ln units
  double weightedRmsResidual = 0.0;  ///< the same, hat-weighted
  int monotoneFixes = 0;        ///< knots raised to keep g non-decreasing
};

/// The hat weight of a code on [0, 2^bits - 1], in [0, 1]: 1 in the middle, falling linearly
/// to 0 at hatMargin() codes from either end (black-level noise and clipped pixels whose noise
/// pulls them below the top code carry no weight).
double hatWeight(double code, int bits);
/// max(1, 2^bits / 64) codes: 4 for 8 bits, 64 for 12 bits.
double hatMargin(int bits);

/// Recovers g from P >= 2 frames of the same static scene (Mono8/16 or RGB8/16, one size and
/// bit depth; RGB channels are pooled as samples of one curve) at distinct exposures dt_j (us):
/// minimise the mean of [w(Z_ij)(g(Z_ij) - ln E_i - ln dt_j)]^2 plus lambda times the mean of
/// [v(k)^2 g''(k)]^2 with g(middle) = 0, solved on the normal equations (cv::solve, Cholesky).
/// Samples are chosen without randomness: a regular grid of candidates with >= 2 weighted codes,
/// sorted by their code sum (monotone in E), taken at evenly spaced values of that sum.
/// Exposure ratios that are all powers of one factor f leave g free up to a function periodic
/// in ln z with period ln f, which only the smoothness term fixes: prefer times like 1, 3, 10,
/// 30 us over 1, 8, 64 us.
Result<DebevecFit> fitDebevecMalik(std::span<const RawFrame> frames, std::span<const double> exposures_us,
                                   const DebevecOptions& options = {});

/// Merges the exposures into one radiance image (same units as the response's table over us):
/// ln E = sum_j w(Z_j) (ln L(Z_j) - ln dt_j) / sum_j w(Z_j); a pixel with no weight in any
/// exposure (all black or all saturated) takes the exposure whose code is nearest the middle
/// (ties: the shortest for bright codes, the longest for dark ones); L = 0 gives 0.
Result<Image> mergeExposures(std::span<const RawFrame> frames, std::span<const double> exposures_us,
                             const Response& response);

/// An 8- or 16-bit image file (PNG, TIFF, PGM, ...) as sensor codes: 1 channel -> Mono8/16,
/// 3 or 4 -> RGB8/16 (alpha dropped). bits = 0 keeps the container depth (8 or 16); a smaller
/// depth (12-bit data in 16-bit files) is checked: a code above 2^bits - 1 is an error.
Result<RawFrame> readExposureImage(const std::filesystem::path& path, int bits = 0);

}  // namespace ls::capture
