#include "processing_cli.h"

#include <charconv>
#include <cmath>

namespace ls::cli {

CLI::Validator integerIn(std::int64_t lo, std::int64_t hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        std::int64_t v = 0;
        const char* end = text.data() + text.size();
        const auto r = std::from_chars(text.data(), end, v);
        if (text.empty() || r.ec != std::errc() || r.ptr != end || v < lo || v > hi) {
          return "'" + text + "' is not a whole number in " + range;
        }
        return {};
      },
      range, "integer range");
}

CLI::Validator nonNegative() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(text, v) || !std::isfinite(v) || v < 0.0) {
          return "'" + text + "' is not a number >= 0";
        }
        return {};
      },
      ">= 0", "non-negative");
}

CLI::Option* addPolarOption(CLI::App& app, PolarSize& size, const std::string& flags,
                            const std::string& help) {
  return app
      .add_option_function<std::string>(
          flags,
          [&size, flags](const std::string& text) {
            Result<PolarSize> s = parsePolarSize(text);
            if (!s) throw CLI::ValidationError(flags, s.error());
            size = s.value();
          },
          help)
      ->default_str(polarSizeName(size));
}

void addProcessingOptions(CLI::App& app, ProcessingOptions& o, const ProcessingFlags& which) {
  if (which.lights) {
    app.add_option_function<std::int64_t>(
           "-n,--lights", [&o](std::int64_t n) { o.lights = static_cast<std::size_t>(n); },
           "Number of lights N")
        ->default_str(std::to_string(o.lights))
        ->check(integerIn(1, kMaxLights));
  }
  if (which.method) {
    addEnumOption(app, "--method", o.method, methodNames(), "method",
                  "Inverse transform, or median cut");
  }
  if (which.pattern) {
    addEnumOption(app, "--pattern", o.pattern, patternNames(), "pattern",
                  "Sample pattern of the inverse transforms");
  }
  if (which.weights) {
    addEnumOption(app, "--weights", o.weighting, weightingNames(), "weighting",
                  "equal: every light carries 1/N of the power (the progressive list); cells: "
                  "the first N positions, each light given the power of its spherical Voronoi "
                  "cell (power conserved exactly; the list of N is not a prefix of 2N's)");
  }
  if (which.cellDirection) {
    addEnumOption(app, "--cell-direction", o.cellDirection, cellDirectionNames(),
                  "cell direction",
                  "With --weights cells: centroid (the cell's power-weighted mean direction) or "
                  "sampled (keep the sampled position)");
  }
  if (which.filter) {
    addEnumOption(app, "--filter", o.filter, filterChoiceNames(), "filter",
                  "Sequences: temporal filter (fir: the paper's taps at 21 fps, a "
                  "Parks-McClellan design at other rates)");
  }
  if (which.fps) {
    app.add_option("--fps", o.fps, "Sequences: frame rate of the input, Hz (0 < F <= 1000)")
        ->capture_default_str()
        ->check(CLI::Validator(
            [](std::string& text) -> std::string {
              double f = 0.0;
              if (!CLI::detail::lexical_cast(text, f) || !std::isfinite(f) || !(f > 0.0) ||
                  f > 1000.0) {
                return "'" + text + "' is not a frame rate in (0, 1000] Hz";
              }
              return {};
            },
            "(0, 1000]", "fps"));
  }
  if (which.polar) addPolarOption(app, o.polar);
}

}  // namespace ls::cli
