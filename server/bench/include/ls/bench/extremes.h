#pragma once
// The numerical-extremes suite of `bench --report`: maps and light counts at the edges of what
// the pipeline takes (black, NaN, +-Inf, negative, a 1e-8 ... 1e8 dynamic range, a hot pixel at
// the zenith, at the horizon and across the phi = 0 seam, N = 0 / 1 / 65536), each written to
// an EXR file and read back the way `sample` reads a map (loadEnvironmentMap: the sanitising
// rule of sanitize.h), then run through the FrameProcessor every command uses. A row says what
// came out: light count, power of the lights against the map's, NaN in the output (there must
// be none), and the errors against the reference quadrature.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "ls/core/processing_options.h"

namespace ls::bench {

struct ExtremesOptions {
  std::filesystem::path workDir;  ///< the case maps are written here as EXR files
  std::vector<Method> methods{Method::Havran, Method::Standard, Method::MedianCut};
  std::size_t lights = 72;        ///< N of the map cases
  std::filesystem::path baseMap;  ///< the real map of the N cases (default: bundled park.exr)
  PolarSize polar = kDefaultPolar;
};

struct ExtremesRow {
  std::string name;         ///< case
  std::string input;        ///< what the case puts in, in words
  std::string method;
  std::size_t n = 0;        ///< lights asked for
  std::size_t lights = 0;   ///< lights produced
  std::uint64_t replaced = 0;  ///< values the sanitising rule replaced on reading the file
  double inputPower = 0.0;  ///< luminance integral of the finite input values (negatives too)
  double mapPower = 0.0;    ///< luminance integral of the sanitised map (Phi_Y)
  double lightPower = 0.0;  ///< luminance of the sum of the lights' rgb
  bool conserveExpected = false;  ///< N >= 1: the lights must carry the map's power
  bool conserved = false;   ///< |lightPower - mapPower| <= kPowerTolerance * mapPower (or both 0)
  std::size_t nonFinite = 0;     ///< non-finite values in the output (directions and rgb)
  std::size_t rawNonFinite = 0;  ///< the same with the unsanitised map given to FrameProcessor
  double diffuse = 0.0;     ///< diffuse error against the sanitised map's reference
  double shadow = 0.0;      ///< shadow error (Figure-6 scene)
};

/// Relative tolerance of "conserved" (float light rgb summed in double).
inline constexpr double kPowerTolerance = 1e-5;

/// Runs every case with every method. Errors (a file that cannot be written or read) throw
/// BenchError.
std::vector<ExtremesRow> runExtremesBench(const ExtremesOptions& options);
/// CSV with a header line: case,input,method,n,lights,replaced,input_power,map_power,
/// light_power,power_ratio,conserve_expected,conserved,non_finite,raw_non_finite,diffuse_error,
/// shadow_error.
void writeExtremesCsv(const std::vector<ExtremesRow>& rows, const std::filesystem::path& path);

}  // namespace ls::bench
